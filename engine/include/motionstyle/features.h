// Clip <-> features: the pose as exp-maps (the network's input) and the root trajectory
// beside it (not fed to the network; the style converter warps and recombines it).
#pragma once

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "motionstyle/autoencoder.h"
#include "motionstyle/clip.h"
#include "motionstyle/feature_layout.h"

namespace motionstyle {

// Per frame: the trajectory joint's horizontal velocity in its own heading frame
// (forward, left; length units per frame, from this frame to the next, zero on the last),
// its heading change to the next frame (radians, zero on the last) and its height.
enum TrajectoryChannel { kForwardVelocity = 0, kLeftVelocity, kHeadingChange, kHeight,
                         kTrajectoryChannels };
using TrajectoryMatrix = Eigen::Matrix<double, Eigen::Dynamic, kTrajectoryChannels, Eigen::RowMajor>;

struct Features {
  RowMatrixXf pose;              // frames x layout.pose_dim(): exp-maps from the reference
  TrajectoryMatrix trajectory;   // frames x 4
  Vec3 start_position = Vec3::Zero();  // trajectory joint's world position at frame 0
  double start_heading = 0;            // its heading at frame 0 (radians about +Y from +Z)

  int num_frames() const { return static_cast<int>(pose.rows()); }
};

// Features of `clip`, which must have the layout's skeleton (names and parents) and frame
// rate; the error names the joints that differ, or the two frame rates.
absl::StatusOr<Features> ToFeatures(const FeatureLayout& layout, const Clip& clip);

// The same for a clip that continues another: each exp-map starts next to `previous_pose`
// (the pose row of the frame before the clip; empty: the principal branch, as above), so
// features appended chunk by chunk are those of the whole clip.
absl::StatusOr<Features> ToFeatures(const FeatureLayout& layout, const Clip& clip, const Eigen::RowVectorXf& previous_pose);

// The clip the features describe, on the layout's skeleton: the inverse of ToFeatures to
// float precision. Joints that are not features keep their rest rotation and offset.
Clip ToClip(const FeatureLayout& layout, const Features& features);

}  // namespace motionstyle
