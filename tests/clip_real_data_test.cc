// BVH <-> Clip on the real bandai motion capture: 22 joints, every one with 6 channels in
// ZXY rotation order, angles anywhere on the circle.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "motionstyle/bvh.h"
#include "motionstyle/clip.h"
#include "test_data.h"

namespace motionstyle {
namespace {

constexpr int kFilesToCheck = 20;

// Every (size / count)-th file, so the sample spans the dataset's motion kinds.
std::vector<std::string> SpreadSample(const std::vector<std::string>& files, int count) {
  std::vector<std::string> sample;
  const int step = std::max<int>(1, static_cast<int>(files.size()) / count);
  for (std::size_t i = 0; i < files.size() && static_cast<int>(sample.size()) < count; i += step) {
    sample.push_back(files[i]);
  }
  return sample;
}

// The rotation channel columns of each joint, in file order.
std::vector<std::vector<int>> RotationColumns(const Bvh& bvh) {
  std::vector<std::vector<int>> columns;
  int column = 0;
  for (const BvhJoint& joint : bvh.joints) {
    columns.emplace_back();
    for (Channel channel : joint.channels) {
      if (channel == Channel::kXrotation || channel == Channel::kYrotation ||
          channel == Channel::kZrotation) {
        columns.back().push_back(column);
      }
      ++column;
    }
  }
  return columns;
}

double Step(const Bvh& bvh, const std::vector<int>& columns, int f) {
  double squared = 0;
  for (int c : columns) squared += std::pow(bvh.motion(f, c) - bvh.motion(f - 1, c), 2);
  return std::sqrt(squared);
}

TEST(ClipRealDataTest, BvhRoundTripKeepsWorldPositions) {
  MOTIONSTYLE_REQUIRE_REAL_DATA();
  const std::vector<std::string> files =
      SpreadSample(::motionstyle::testing::RealBvhFiles("dataset-2"), kFilesToCheck);
  ASSERT_EQ(static_cast<int>(files.size()), kFilesToCheck);
  for (const std::string& path : files) {
    SCOPED_TRACE(path);
    const absl::StatusOr<Bvh> original = ReadBvhFile(path);
    ASSERT_TRUE(original.ok()) << original.status();
    const absl::StatusOr<Clip> clip = ClipFromBvh(*original);
    ASSERT_TRUE(clip.ok()) << clip.status();
    ASSERT_EQ(clip->num_joints(), 22);  // joint_Root above the 21 body joints
    ASSERT_NEAR(clip->frame_rate, 30, 1e-3);

    const absl::StatusOr<Bvh> written = BvhFromClip(*clip, *original);
    ASSERT_TRUE(written.ok()) << written.status();
    const absl::StatusOr<Clip> again = ClipFromBvh(*written);
    ASSERT_TRUE(again.ok()) << again.status();

    const std::vector<Vec3> before = WorldPositions(*clip);
    const std::vector<Vec3> after = WorldPositions(*again);
    ASSERT_EQ(before.size(), after.size());
    double worst = 0;
    for (std::size_t i = 0; i < before.size(); ++i) {
      worst = std::max(worst, (before[i] - after[i]).norm());
    }
    EXPECT_LE(worst, 1e-6) << "cm";

    // Each frame's angles are the decomposition nearest the previous frame's, so the written
    // curves never move further per frame than the file's own (which is one candidate).
    const std::vector<std::vector<int>> columns = RotationColumns(*original);
    for (int f = 1; f < original->num_frames(); ++f) {
      for (std::size_t j = 0; j < columns.size(); ++j) {
        ASSERT_LE(Step(*written, columns[j], f), Step(*original, columns[j], f) + 1e-6)
            << "joint " << original->joints[j].name << " frame " << f;
      }
    }
  }
}

}  // namespace
}  // namespace motionstyle
