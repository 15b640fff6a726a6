#include "motionstyle/features.h"

#include <cmath>
#include <vector>

#include "absl/strings/str_cat.h"

namespace motionstyle {
namespace {

// Wraps an angle difference into (-pi, pi].
double WrapAngle(double a) {
  a = std::remainder(a, 2 * M_PI);
  return a <= -M_PI ? a + 2 * M_PI : a;
}

Vec3 Horizontal(const Vec3& v) { return Vec3(v.x(), 0, v.z()); }

}  // namespace

absl::StatusOr<Features> ToFeatures(const FeatureLayout& layout, const Clip& clip) {
  return ToFeatures(layout, clip, Eigen::RowVectorXf());
}

absl::StatusOr<Features> ToFeatures(const FeatureLayout& layout, const Clip& clip, const Eigen::RowVectorXf& previous_pose) {
  if (previous_pose.size() != 0 && previous_pose.size() != layout.pose_dim())
    return absl::InvalidArgumentError(absl::StrCat("previous pose has ", previous_pose.size(), " values, expected ",
                                                   layout.pose_dim()));
  if (const std::string mismatch = DescribeSkeletonMismatch(layout, clip.skeleton); !mismatch.empty())
    return absl::InvalidArgumentError(absl::StrCat("skeleton differs from the model's: ", mismatch));
  if (!SameFrameRate(clip.frame_rate, layout.frame_rate))
    return absl::InvalidArgumentError(absl::StrCat("frame rate: expected ", layout.frame_rate, " frames/s, got ",
                                                   clip.frame_rate, " (resample first)"));
  const Clip folded = FoldTrajectoryAncestors(layout, clip);
  const int frames = folded.num_frames;
  const int t = layout.trajectory_joint;
  const Vec3 ancestors_offset = TrajectoryAncestorsOffset(layout);

  Features out;
  out.pose.resize(frames, layout.pose_dim());
  out.trajectory.setZero(frames, kTrajectoryChannels);
  std::vector<double> heading(frames);
  std::vector<Vec3> position(frames);
  for (int f = 0; f < frames; ++f) {
    heading[f] = HeadingOf(layout, folded.rotation(f, t));
    position[f] = ancestors_offset + folded.translation(f, t);
  }
  for (int f = 0; f < frames; ++f) {
    out.trajectory(f, kHeight) = position[f].dot(kUp);
    if (f + 1 < frames) {
      const Quat to_local = QuatFromAxisAngle(kUp, -heading[f]);
      const Vec3 step = to_local * Horizontal(position[f + 1] - position[f]);
      out.trajectory(f, kForwardVelocity) = step.z();
      out.trajectory(f, kLeftVelocity) = step.x();
      out.trajectory(f, kHeadingChange) = WrapAngle(heading[f + 1] - heading[f]);
    }
  }
  if (frames > 0) {
    out.start_position = position[0];
    out.start_heading = heading[0];
  }

  // Every joint's rotations relative to its reference, joint after joint: one batch of
  // exp maps for the whole clip.
  const int r = static_cast<int>(layout.rotating_joints.size());
  const std::size_t track = static_cast<std::size_t>(frames);
  std::vector<Quat> relative(r * track);
  for (int i = 0; i < r; ++i) {
    const int j = layout.rotating_joints[i];
    const Quat from_reference = layout.reference[i].conjugate();
    for (int f = 0; f < frames; ++f) {
      Quat q = folded.rotation(f, j);
      if (j == t) q = QuatFromAxisAngle(kUp, -heading[f]) * q;
      relative[i * track + f] = from_reference * q;  // both exp-maps normalise it
    }
  }
  std::vector<Vec3> exp_maps(r * track), previous(r);
  if (previous_pose.size() != 0) {
    for (int i = 0; i < r; ++i) previous[i] = previous_pose.segment<3>(3 * i).transpose().cast<double>();
    ContinuousExpMaps(r, frames, frames, relative.data(), previous.data(), exp_maps.data());
  } else if (frames > 0) {
    // The first frame takes the principal branch: relative to the reference it is small,
    // so every clip starts on the same branch; later frames stay continuous.
    for (int i = 0; i < r; ++i) previous[i] = exp_maps[i * track] = ExpMapFromQuat(relative[i * track]);
    ContinuousExpMaps(r, frames - 1, frames, relative.data() + 1, previous.data(), exp_maps.data() + 1);
  }
  for (int i = 0; i < r; ++i)
    for (int f = 0; f < frames; ++f) out.pose.block<1, 3>(f, 3 * i) = exp_maps[i * track + f].cast<float>().transpose();
  return out;
}

Clip ToClip(const FeatureLayout& layout, const Features& features) {
  const int frames = features.num_frames();
  const int t = layout.trajectory_joint;
  Clip clip = RestClip(layout.skeleton, frames, layout.frame_rate);
  const Vec3 ancestors_offset = TrajectoryAncestorsOffset(layout);

  double heading = features.start_heading;
  Vec3 position = features.start_position;
  std::vector<Quat> local(layout.rotating_joints.size());
  for (int f = 0; f < frames; ++f) {
    const Quat heading_rotation = QuatFromAxisAngle(kUp, heading);
    Vec3 p = Horizontal(position) + kUp * features.trajectory(f, kHeight);
    QuatsFromExpMaps(static_cast<int>(local.size()), features.pose.row(f).data(), local.data());
    for (std::size_t i = 0; i < layout.rotating_joints.size(); ++i) {
      const int j = layout.rotating_joints[i];
      Quat q = layout.reference[i] * local[i];
      if (j == t) q = heading_rotation * q;
      clip.rotation(f, j) = q.normalized();
    }
    clip.translation(f, t) = p - ancestors_offset;
    const Vec3 step(features.trajectory(f, kLeftVelocity), 0, features.trajectory(f, kForwardVelocity));
    position = p + heading_rotation * step;
    heading += features.trajectory(f, kHeadingChange);
  }
  return clip;
}

}  // namespace motionstyle
