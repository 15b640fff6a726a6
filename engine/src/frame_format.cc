#include "motionstyle/frame_format.h"

#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"

namespace motionstyle {
namespace {

// A quaternion whose norm is further than this from 1 is refused rather than normalised.
constexpr double kUnitTolerance = 0.01;
// BvhFromClip's tolerance for motion a layout has no value for.
constexpr double kDropTolerance = 1e-6;
constexpr double kDegreesPerRadian = 180 / 3.14159265358979323846;

}  // namespace

const char* FrameFormatName(FrameFormat format) {
  return format == FrameFormat::kQuaternions ? "quaternions" : "channels";
}

FrameCodec::FrameCodec(const Bvh& layout, FrameFormat format) : format_(format), plan_(layout) {
  for (const BvhJoint& bvh_joint : layout.joints) {
    Joint& joint = joints_.emplace_back();
    for (Channel c : bvh_joint.channels) (IsRotation(c) ? joint.rotates : joint.positioned) = true;
    joint.first = values_per_frame_;
    values_per_frame_ += format == FrameFormat::kChannels ? static_cast<int>(bvh_joint.channels.size())
                                                          : (joint.positioned ? 3 : 0) + (joint.rotates ? 4 : 0);
  }
  angles_.assign(joints_.size(), Vec3::Zero());
  previous_.assign(joints_.size(), Quat::Identity());
}

int FrameCodec::JointOfValue(int column) const {
  int joint = 0;
  while (joint + 1 < num_joints() && column >= joints_[joint + 1].first) ++joint;
  return joint;
}

std::string FrameCodec::ValueName(int column) const {
  const int j = JointOfValue(column);
  const int within = column - joints_[j].first;
  if (format_ == FrameFormat::kChannels) return std::string(ChannelName(plan_.channel(j, within)));
  static const char* const kAxis[] = {"x", "y", "z", "w"};
  if (joints_[j].positioned && within < 3) return absl::StrCat("translation ", kAxis[within]);
  return absl::StrCat("rotation ", kAxis[within - (joints_[j].positioned ? 3 : 0)]);
}

absl::Status FrameCodec::CheckFrame(const double* values, int frame, long first_index) const {
  auto refuse = [&](int column, const std::string& what) {
    const int j = JointOfValue(column);
    return absl::InvalidArgumentError(absl::StrCat("value ", first_index + column, " (frame ", frame, ", joint '",
                                                   plan_.joint_name(j), "' ", ValueName(column), ") ", what));
  };
  // Branch-free over the frame (a NaN compares false), then the first culprit if any.
  bool finite = true;
  for (int i = 0; i < values_per_frame_; ++i) finite &= std::abs(values[i]) <= std::numeric_limits<double>::max();
  if (!finite)
    for (int i = 0; i < values_per_frame_; ++i)
      if (!std::isfinite(values[i])) return refuse(i, absl::StrCat("is ", values[i], ": values must be finite"));
  if (format_ == FrameFormat::kQuaternions) {
    for (const Joint& joint : joints_) {
      if (!joint.rotates) continue;
      const int q = joint.first + (joint.positioned ? 3 : 0);
      // The norm within 1 % of 1: its square within [0.99^2, 1.01^2].
      const double squared = values[q] * values[q] + values[q + 1] * values[q + 1] + values[q + 2] * values[q + 2] +
                             values[q + 3] * values[q + 3];
      if (!(squared >= (1 - kUnitTolerance) * (1 - kUnitTolerance) &&
            squared <= (1 + kUnitTolerance) * (1 + kUnitTolerance)))
        return refuse(q, absl::StrCat("begins a quaternion of norm ", std::sqrt(squared),
                                      ": expected a unit quaternion (x y z w, norm 1 within 1 %)"));
    }
  }
  return absl::OkStatus();
}

void FrameCodec::Decode(const double* values, const Vec3* offsets, Quat* rotations, Vec3* translations) const {
  if (format_ == FrameFormat::kChannels) {
    plan_.DecodeFrame(values, offsets, rotations, translations);
    return;
  }
  for (std::size_t j = 0; j < joints_.size(); ++j) {
    const Joint& joint = joints_[j];
    const double* v = values + joint.first;
    if (joint.positioned) {
      translations[j] = Vec3(v[0], v[1], v[2]);
      v += 3;
    } else {
      translations[j] = offsets[j];
    }
    rotations[j] = joint.rotates ? Quat(v[3], v[0], v[1], v[2]).normalized() : Quat::Identity();
  }
}

absl::Status FrameCodec::Encode(const Quat* rotations, const Vec3* translations, const Vec3* offsets, int frame,
                                double* values) {
  const bool continuous = started_;
  started_ = true;
  if (format_ == FrameFormat::kChannels)
    return plan_.EncodeFrame(rotations, translations, offsets, frame, continuous, angles_.data(), values);
  for (std::size_t j = 0; j < joints_.size(); ++j) {
    const Joint& joint = joints_[j];
    double* v = values + joint.first;
    if (joint.positioned) {
      v[0] = translations[j].x(), v[1] = translations[j].y(), v[2] = translations[j].z();
      v += 3;
    } else if (const double moved = (translations[j] - offsets[j]).cwiseAbs().maxCoeff();
               moved > kDropTolerance * std::max(1.0, offsets[j].cwiseAbs().maxCoeff())) {
      return absl::InvalidArgumentError(absl::StrCat("joint '", plan_.joint_name(static_cast<int>(j)),
                                                     "' has no position channel in the layout but moves ", moved,
                                                     " from its offset in frame ", frame));
    }
    if (joint.rotates) {
      // The sign nearer the previous frame's: q and -q are one rotation, and an engine that
      // blends or slerps the frames it receives wants no flips.
      const Quat q = continuous ? QuatCloseTo(rotations[j], previous_[j]) : rotations[j];
      previous_[j] = q;
      v[0] = q.x(), v[1] = q.y(), v[2] = q.z(), v[3] = q.w();
    } else if (const double angle = 2 * std::atan2(rotations[j].vec().norm(), std::abs(rotations[j].w()));
               angle > kDropTolerance) {
      return absl::InvalidArgumentError(absl::StrCat("joint '", plan_.joint_name(static_cast<int>(j)),
                                                     "' has no rotation channels in the layout but rotates by ",
                                                     angle * kDegreesPerRadian, " degrees in frame ", frame));
    }
  }
  return absl::OkStatus();
}

}  // namespace motionstyle
