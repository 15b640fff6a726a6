// Frames indexed from a moving base (engine-internal, the stream converter's state): items are
// appended at the end and dropped from the front once nothing needs them, so an endless stream
// holds a bounded window. Each window is a ring: appending and dropping cost O(1), and once the
// ring has reached the window's size nothing is allocated (a std::deque of Eigen rows
// allocated each frame's row on the heap and freed it when dropped). Rows (Eigen row vectors)
// are kept in one buffer and read as Eigen::Map views (below).
//
// References and views into a window are invalidated by push_back (when the ring grows) and
// by DropBefore, as for a std::vector.
#ifndef MOTIONSTYLE_ENGINE_SRC_FRAME_WINDOW_H_
#define MOTIONSTYLE_ENGINE_SRC_FRAME_WINDOW_H_

#include <algorithm>
#include <cassert>
#include <cstddef>
#include <utility>
#include <vector>

#include <Eigen/Core>

namespace motionstyle {

// Slots a ring grows to when every one of its `slots` holds an item: a quarter more, and at
// least 16 more, so a window reaches its size in a few steps and holds at most 1.25 times the
// most items it ever held at once, plus 16.
inline long GrownSlots(long slots) { return slots + slots / 4 + 16; }

template <typename T>
class Window {
 public:
  Window() = default;
  explicit Window(long base) : base_(base) {}  // the first item pushed is item `base`
  void push_back(T v) {
    if (count_ == static_cast<long>(slots_.size())) {
      std::vector<T> grown(static_cast<std::size_t>(GrownSlots(count_)));
      for (long k = 0; k < count_; ++k) grown[static_cast<std::size_t>(k)] = std::move(At(k));
      slots_.swap(grown);
      head_ = 0;
    }
    At(count_) = std::move(v);
    ++count_;
  }
  long begin() const { return base_; }
  long end() const { return base_ + count_; }
  std::size_t size() const { return static_cast<std::size_t>(count_); }
  const T& operator[](long i) const { return At(i - base_); }
  T& operator[](long i) { return At(i - base_); }
  // Drops every item before `i`.
  void DropBefore(long i) {
    const long n = std::clamp(i - base_, 0L, count_);
    head_ = slots_.empty() ? 0 : (head_ + n) % static_cast<long>(slots_.size());
    count_ -= n;
    base_ += n;
  }
  // The ring's bytes (not what an item owns on the heap).
  std::size_t Bytes() const { return slots_.size() * sizeof(T); }

 private:
  // The held item at offset k (0 <= k <= count_ < slots).
  T& At(long k) { return slots_[Wrap(head_ + k)]; }
  const T& At(long k) const { return slots_[Wrap(head_ + k)]; }
  std::size_t Wrap(long at) const {
    const long n = static_cast<long>(slots_.size());
    return static_cast<std::size_t>(at >= n ? at - n : at);
  }
  std::vector<T> slots_;
  long head_ = 0, count_ = 0;  // count_ items from slot head_ on, wrapping at the end
  long base_ = 0;
};

// Rows of one width (Eigen row vectors of floats or doubles) in a ring: row i is a view
// (Eigen::Map) into one buffer, which grows as GrownSlots says. Each row starts on Eigen's
// largest alignment, as a heap-allocated Eigen row does, so Eigen's vectorised loops split a
// row as they split a heap row's.
template <typename Scalar>
class Window<Eigen::Matrix<Scalar, 1, Eigen::Dynamic, Eigen::RowMajor>> {
 public:
  using Row = Eigen::Matrix<Scalar, 1, Eigen::Dynamic, Eigen::RowMajor>;
  using RowMap = Eigen::Map<Row, Eigen::AlignedMax>;
  using ConstRowMap = Eigen::Map<const Row, Eigen::AlignedMax>;

  Window() = default;
  explicit Window(long base) : base_(base) {}  // the first row pushed is row `base`
  // Appends a row; the first row sets the window's width, every later one must have it. `v` may
  // be a view of one of this window's own rows.
  template <typename Derived>
  void push_back(const Eigen::MatrixBase<Derived>& v) {
    if (width_ < 0) {
      width_ = v.size();
      constexpr long kAlign = std::max(1L, static_cast<long>(EIGEN_MAX_ALIGN_BYTES / sizeof(Scalar)));
      stride_ = kAlign * ((width_ + kAlign - 1) / kAlign);
    }
    assert(v.size() == width_);
    if (rows_ == slots_) {
      scratch_ = v;  // evaluated before the rows it may read move
      Grow(GrownSlots(slots_));
      RowMap(Slot(rows_), width_) = scratch_;
    } else {
      RowMap(Slot(rows_), width_) = v;
    }
    ++rows_;
  }
  long begin() const { return base_; }
  long end() const { return base_ + rows_; }
  std::size_t size() const { return static_cast<std::size_t>(rows_); }
  long width() const { return width_; }
  ConstRowMap operator[](long i) const { return ConstRowMap(Slot(i - base_), width_); }
  RowMap operator[](long i) { return RowMap(Slot(i - base_), width_); }
  // Copies rows [from, to) into the rows of `out` from `out_row` on: begin() <= from <= to <= end().
  template <typename Derived>
  void CopyRows(long from, long to, Eigen::MatrixBase<Derived>& out, long out_row) const {
    assert(begin() <= from && from <= to && to <= end());
    for (long i = from; i < to;) {
      const long at = (head_ + i - base_) % std::max(slots_, 1L), n = std::min(to - i, slots_ - at);
      out.middleRows(out_row + i - from, n) =
          RowsMap(data_.data() + at * stride_, n, width_, Eigen::OuterStride<>(stride_));
      i += n;
    }
  }
  // Drops every row before `i`.
  void DropBefore(long i) {
    const long n = std::clamp(i - base_, 0L, rows_);
    head_ = slots_ > 0 ? (head_ + n) % slots_ : 0;
    rows_ -= n;
    base_ += n;
  }
  std::size_t Bytes() const { return (data_.size() + static_cast<std::size_t>(scratch_.size())) * sizeof(Scalar); }

 private:
  using RowsMap = Eigen::Map<const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>, 0,
                             Eigen::OuterStride<>>;
  // The slot of the held row at offset k (0 <= k <= rows_).
  Scalar* Slot(long k) { return data_.data() + Wrap(head_ + k) * stride_; }
  const Scalar* Slot(long k) const { return data_.data() + Wrap(head_ + k) * stride_; }
  long Wrap(long at) const { return at >= slots_ ? at - slots_ : at; }
  // Moves the held rows to the start of a buffer of `slots` rows.
  void Grow(long slots) {
    Buffer grown(static_cast<std::size_t>(slots * stride_));
    for (long k = 0; k < rows_; ++k) std::copy_n(Slot(k), stride_, grown.data() + k * stride_);
    data_.swap(grown);
    slots_ = slots;
    head_ = 0;
  }
  using Buffer = std::vector<Scalar, Eigen::aligned_allocator<Scalar>>;
  Buffer data_;
  Row scratch_;
  long width_ = -1, stride_ = 0;      // a row's values, and the buffer's values per row
  long slots_ = 0, head_ = 0, rows_ = 0;  // rows_ rows held from slot head_ on, wrapping at slots_
  long base_ = 0;
};

}  // namespace motionstyle

#endif  // MOTIONSTYLE_ENGINE_SRC_FRAME_WINDOW_H_
