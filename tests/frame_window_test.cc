// The stream converter's frame windows (engine/src/frame_window.h) against a std::deque doing
// the same appends and drops: the same items at the same indices across the rings' ends, rows
// aligned as Eigen's heap rows are, a row appended from a view of the window's own rows while
// the ring grows, and the memory bound the header states.
#include "../engine/src/frame_window.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <deque>
#include <random>

namespace motionstyle {
namespace {

using RowWindow = Window<Eigen::RowVectorXf>;

// Random appends and drops: 500 steps of growing by about 1.5 items a step, then 500 of
// shrinking, and so on.
template <typename Check>
void RandomWalk(int steps, unsigned seed, Check check) {
  std::mt19937 rng(seed);
  for (int step = 0; step < steps; ++step) {
    const bool growing = (step / 500) % 2 == 0;
    check(static_cast<int>(rng() % 9), static_cast<int>(rng() % (growing ? 6 : 13)));
  }
}

// Drops `drop` items from the front of the window and of its reference (fewer when they hold
// fewer), after noting the most they held; both must then hold the same count from `base`.
template <typename W, typename D>
void DropFront(W& window, D& reference, int drop, long* base, long* peak) {
  *peak = std::max(*peak, static_cast<long>(reference.size()));
  const long dropped = std::min<long>(drop, static_cast<long>(reference.size()));
  window.DropBefore(window.begin() + drop);
  for (long d = 0; d < dropped; ++d) reference.pop_front();
  *base += dropped;
  ASSERT_EQ(window.begin(), *base);
  ASSERT_EQ(window.size(), reference.size());
}

TEST(FrameWindowTest, RowsAreTheDequesRowsAfterAnyAppendsAndDrops) {
  for (const int width : {1, 7, 32, 63, 256}) {
    RowWindow window(5);
    std::deque<Eigen::RowVectorXf> reference;
    long base = 5, peak = 0, value = 0;
    RandomWalk(3000, 17 + width, [&](int push, int drop) {
      for (int p = 0; p < push; ++p) {
        Eigen::RowVectorXf row = Eigen::RowVectorXf::LinSpaced(width, static_cast<float>(value), value + 1.0f);
        ++value;
        if (!reference.empty() && p % 2 == 1) {
          // From a view of the window's own newest row: it must survive the ring growing. The
          // old ring is freed by then, so a push_back that read the view after growing would
          // mostly still see the right values here; ASan (CI's sanitizer stage) sees the read.
          row = reference.back() + row;
          window.push_back(window[window.end() - 1] + Eigen::RowVectorXf::LinSpaced(width, value - 1.0f, value + 0.0f));
        } else {
          window.push_back(row);
        }
        reference.push_back(row);
      }
      DropFront(window, reference, drop, &base, &peak);
      for (long i = window.begin(); i < window.end(); ++i) {
        ASSERT_EQ(window[i], reference[static_cast<std::size_t>(i - base)]) << "width " << width << ", row " << i;
        ASSERT_EQ(reinterpret_cast<std::uintptr_t>(window[i].data()) % EIGEN_MAX_ALIGN_BYTES, 0u);
      }
      // A copy of any run of rows, across the ring's end too.
      if (reference.size() >= 2) {
        const long from = window.begin() + 1, to = window.end();
        Eigen::MatrixXf out = Eigen::MatrixXf::Constant(to - from + 2, width, -1);
        window.CopyRows(from, to, out, 2);
        for (long i = from; i < to; ++i) ASSERT_EQ(out.row(i - from + 2), reference[static_cast<std::size_t>(i - base)]);
        ASSERT_TRUE((out.topRows(2).array() == -1).all());
      }
    });
    // The header's bound: the ring holds at most 1.25 times the most rows held at once, plus 16,
    // rows padded to Eigen's alignment (and one row of scratch).
    const long align = EIGEN_MAX_ALIGN_BYTES / static_cast<long>(sizeof(float));
    const long stride = align * ((width + align - 1) / align);
    EXPECT_LE(window.Bytes(), (static_cast<std::size_t>(1.25 * peak + 16) * stride + width) * sizeof(float))
        << "width " << width << ", peak " << peak;
  }
}

TEST(FrameWindowTest, ItemsAreTheDequesItemsAndTheRingStaysWithinItsBound) {
  Window<double> window;
  std::deque<double> reference;
  long base = 0, peak = 0, value = 0;
  std::size_t most_bytes = 0;
  RandomWalk(5000, 3, [&](int push, int drop) {
    for (int p = 0; p < push; ++p) {
      window.push_back(static_cast<double>(value));
      reference.push_back(static_cast<double>(value++));
    }
    DropFront(window, reference, drop, &base, &peak);
    for (long i = window.begin(); i < window.end(); ++i) ASSERT_EQ(window[i], reference[static_cast<std::size_t>(i - base)]);
    most_bytes = std::max(most_bytes, window.Bytes());
  });
  EXPECT_LE(most_bytes, static_cast<std::size_t>(1.25 * peak + 16) * sizeof(double));
  // Dropping past the end drops what is held and moves the base to the end only.
  window.DropBefore(window.end() + 100);
  EXPECT_EQ(window.size(), 0u);
  EXPECT_EQ(window.begin(), base + static_cast<long>(reference.size()));
}

}  // namespace
}  // namespace motionstyle
