// Every real capture of the shared data set reads, has the expected skeleton and frame
// rate, and survives FormatBvh -> ParseBvh. Skips (saying how to run it) without the data.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <vector>

#include "gtest/gtest.h"
#include "motionstyle/bvh.h"
#include "test_data.h"

namespace motionstyle {
namespace {

// The Bandai skeleton: a ROOT "joint_Root" that stays at the origin, and 21 JOINTs below it.
constexpr int kJoints = 1 + 21;
constexpr double kFrameTime = 1.0 / 30;
constexpr double kRoundTripTolerance = 1e-4;

// Empty if `path` passes every check, else what went wrong.
std::string CheckFile(const std::string& path, std::size_t* bytes) {
  const absl::StatusOr<Bvh> bvh = ReadBvhFile(path);
  if (!bvh.ok()) return bvh.status().ToString();
  if (static_cast<int>(bvh->joints.size()) != kJoints || bvh->joints[0].name != "joint_Root") {
    return path + ": " + std::to_string(bvh->joints.size()) +
           " joints, expected joint_Root and 21 below it";
  }
  // Files write 0.0333333, 1/30 to the 6 digits they keep.
  if (std::abs(bvh->frame_time - kFrameTime) > 1e-6) {
    return path + ": frame time " + std::to_string(bvh->frame_time) + ", expected 1/30";
  }
  if (bvh->num_frames() == 0) return path + ": no frames";

  const std::string text = FormatBvh(*bvh);
  *bytes = text.size();
  const absl::StatusOr<Bvh> back = ParseBvh(text, path + " (formatted)");
  if (!back.ok()) return back.status().ToString();
  if (back->num_frames() != bvh->num_frames() || back->num_channels() != bvh->num_channels()) {
    return path + ": the formatted file has another shape";
  }
  for (int i = 0; i < kJoints; ++i) {
    const BvhJoint& a = bvh->joints[i];
    const BvhJoint& b = back->joints[i];
    if (a.name != b.name || a.parent != b.parent || a.channels != b.channels ||
        a.has_end_site != b.has_end_site ||
        (a.offset - b.offset).cwiseAbs().maxCoeff() > kRoundTripTolerance ||
        (a.end_site_offset - b.end_site_offset).cwiseAbs().maxCoeff() > kRoundTripTolerance) {
      return path + ": joint " + a.name + " differs after the round trip";
    }
  }
  const double worst = (bvh->motion - back->motion).cwiseAbs().maxCoeff();
  if (!(worst <= kRoundTripTolerance)) {
    return path + ": motion differs by " + std::to_string(worst) + " after the round trip";
  }
  return "";
}

TEST(BvhRealDataTest, EveryFileReadsAndRoundTrips) {
  MOTIONSTYLE_REQUIRE_REAL_DATA();
  std::vector<std::string> files = testing::RealBvhFiles("dataset-1");
  const std::vector<std::string> second = testing::RealBvhFiles("dataset-2");
  EXPECT_EQ(files.size(), 174u);
  EXPECT_EQ(second.size(), 778u);
  files.insert(files.end(), second.begin(), second.end());

  const auto start = std::chrono::steady_clock::now();
  std::vector<std::string> failures(files.size());
  std::vector<std::size_t> bytes(files.size(), 0);
  // Files are independent: spread them over the cores. Failures are collected, not asserted,
  // inside the parallel loop.
#pragma omp parallel for schedule(dynamic)
  for (int i = 0; i < static_cast<int>(files.size()); ++i)
    failures[i] = CheckFile(files[i], &bytes[i]);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  int failed = 0;
  for (const std::string& failure : failures) {
    if (!failure.empty() && ++failed <= 20) ADD_FAILURE() << failure;
  }
  EXPECT_EQ(failed, 0) << "files failing";
  std::size_t total = 0;
  for (std::size_t b : bytes) total += b;
  std::printf("%zu files, %.1f MB formatted, read + format + parse in %.2f s\n", files.size(),
              total / 1e6, seconds);
}

}  // namespace
}  // namespace motionstyle
