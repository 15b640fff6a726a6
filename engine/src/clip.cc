#include "motionstyle/clip.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <string>
#include <unordered_set>

#include "absl/container/inlined_vector.h"
#include "absl/strings/str_cat.h"

namespace motionstyle {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kRadiansPerDegree = kPi / 180;

// How far a clip may move a value that its BVH layout has no channel for (radians for
// rotations; file length units, relative above 1, for translations) before BvhFromClip
// refuses rather than silently dropping the motion.
constexpr double kDropTolerance = 1e-6;

// Below this many frames WorldPositions stays on one thread: the pool costs more than FK.
constexpr int kMinFramesToParallelise = 64;

// 0 = X, 1 = Y, 2 = Z, for position and rotation channels alike.
int Axis(Channel channel) {
  switch (channel) {
    case Channel::kXposition:
    case Channel::kXrotation:
      return 0;
    case Channel::kYposition:
    case Channel::kYrotation:
      return 1;
    case Channel::kZposition:
    case Channel::kZrotation:
      return 2;
  }
  return 0;
}

std::string AxisLetter(int axis) { return std::string(1, "XYZ"[axis]); }

// Column of each joint's first channel in the motion matrix.
std::vector<int> FirstChannels(const Bvh& bvh) {
  std::vector<int> first(bvh.joints.size());
  int column = 0;
  for (std::size_t j = 0; j < bvh.joints.size(); ++j) {
    first[j] = column;
    column += static_cast<int>(bvh.joints[j].channels.size());
  }
  return first;
}

int TotalChannels(const Bvh& bvh) {
  int total = 0;
  for (const BvhJoint& joint : bvh.joints) total += static_cast<int>(joint.channels.size());
  return total;
}

// The axes of a joint's rotation channels, in file order (outermost rotation first).
std::vector<int> RotationAxes(const BvhJoint& joint) {
  std::vector<int> axes;
  for (Channel channel : joint.channels) {
    if (IsRotation(channel)) axes.push_back(Axis(channel));
  }
  return axes;
}

std::string AxisLetters(const std::vector<int>& axes) {
  std::string letters;
  for (int axis : axes) letters += AxisLetter(axis);
  return letters;
}

// A translation has one value per axis, so two position channels on one axis contradict.
absl::Status CheckPositionChannels(const BvhJoint& joint, const char* caller) {
  bool seen[3] = {false, false, false};
  for (Channel channel : joint.channels) {
    if (IsRotation(channel)) continue;
    const int axis = Axis(channel);
    if (seen[axis]) {
      return absl::InvalidArgumentError(absl::StrCat(caller, ": joint '", joint.name,
                                                     "' has two ", AxisLetter(axis),
                                                     "position channels"));
    }
    seen[axis] = true;
  }
  return absl::OkStatus();
}

// The root comes first, every other joint's parent precedes it, and names are unique: what
// Skeleton needs.
absl::Status CheckHierarchy(const Bvh& bvh) {
  if (bvh.joints.empty()) return absl::InvalidArgumentError("ClipFromBvh: the BVH has no joints");
  std::unordered_set<std::string> names;
  for (std::size_t j = 0; j < bvh.joints.size(); ++j) {
    const BvhJoint& joint = bvh.joints[j];
    const int parent = joint.parent;
    if (j == 0 && parent != -1) {
      return absl::InvalidArgumentError(absl::StrCat(
          "ClipFromBvh: the first joint '", joint.name, "' must be the root (parent -1), not ",
          parent));
    }
    if (j > 0 && (parent < 0 || parent >= static_cast<int>(j))) {
      return absl::InvalidArgumentError(absl::StrCat(
          "ClipFromBvh: joint '", joint.name, "' (index ", j, ") has parent ", parent,
          "; only the first joint may be a root and every parent must precede its children"));
    }
    if (!names.insert(joint.name).second) {
      return absl::InvalidArgumentError(
          absl::StrCat("ClipFromBvh: joint name '", joint.name, "' appears twice"));
    }
    if (!joint.offset.allFinite() || !joint.end_site_offset.allFinite()) {
      return absl::InvalidArgumentError(
          absl::StrCat("ClipFromBvh: joint '", joint.name, "' has a non-finite offset"));
    }
    if (absl::Status status = CheckPositionChannels(joint, "ClipFromBvh"); !status.ok()) {
      return status;
    }
  }
  return absl::OkStatus();
}

absl::Status CheckMotion(const Bvh& bvh) {
  if (!(bvh.frame_time > 0) || !std::isfinite(bvh.frame_time)) {
    return absl::InvalidArgumentError(
        absl::StrCat("ClipFromBvh: frame time must be positive and finite, got ", bvh.frame_time));
  }
  const int channels = TotalChannels(bvh);
  if (bvh.num_channels() != channels) {
    return absl::InvalidArgumentError(absl::StrCat("ClipFromBvh: the joints have ", channels,
                                                   " channels but the motion has ",
                                                   bvh.num_channels(), " columns"));
  }
  if (bvh.motion.allFinite()) return absl::OkStatus();
  const std::vector<int> first = FirstChannels(bvh);
  for (int f = 0; f < bvh.num_frames(); ++f) {
    for (std::size_t j = 0; j < bvh.joints.size(); ++j) {
      for (int c = 0; c < static_cast<int>(bvh.joints[j].channels.size()); ++c) {
        if (!std::isfinite(bvh.motion(f, first[j] + c))) {
          return absl::InvalidArgumentError(
              absl::StrCat("ClipFromBvh: joint '", bvh.joints[j].name, "' has a non-finite value",
                           " in frame ", f, ", channel ", c));
        }
      }
    }
  }
  return absl::OkStatus();
}


// A Clip that other code built by hand may be inconsistent; BvhFromClip indexes by these sizes.
absl::Status CheckClip(const Clip& clip) {
  const Skeleton& skeleton = clip.skeleton;
  const std::size_t joints = skeleton.names.size();
  if (joints == 0) return absl::InvalidArgumentError("BvhFromClip: the clip has no joints");
  if (skeleton.parents.size() != joints || skeleton.offsets.size() != joints ||
      skeleton.has_end_site.size() != joints || skeleton.end_sites.size() != joints) {
    return absl::InvalidArgumentError(
        "BvhFromClip: the clip's skeleton has per-joint arrays of different lengths");
  }
  if (clip.num_frames < 0 ||
      clip.rotations.size() != static_cast<std::size_t>(clip.num_frames) * joints ||
      clip.translations.size() != static_cast<std::size_t>(clip.num_frames) * joints) {
    return absl::InvalidArgumentError(absl::StrCat(
        "BvhFromClip: the clip has ", clip.num_frames, " frames of ", joints, " joints but ",
        clip.rotations.size(), " rotations and ", clip.translations.size(), " translations"));
  }
  if (!(clip.frame_rate > 0) || !std::isfinite(clip.frame_rate)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "BvhFromClip: frame rate must be positive and finite, got ", clip.frame_rate));
  }
  return absl::OkStatus();
}

// Same joint names and parents in the same order: then the layout's channels can carry the
// clip's motion and its hierarchy is the clip's.
absl::Status CheckLayoutMatches(const Clip& clip, const Bvh& layout) {
  const Skeleton& skeleton = clip.skeleton;
  const int joints = skeleton.num_joints();
  const int layout_joints = static_cast<int>(layout.joints.size());
  for (int j = 0; j < std::max(joints, layout_joints); ++j) {
    if (j >= layout_joints) {
      return absl::InvalidArgumentError(
          absl::StrCat("BvhFromClip: the layout has no joint ", j, " for the clip's joint '",
                       skeleton.names[j], "'"));
    }
    const BvhJoint& joint = layout.joints[j];
    if (j >= joints) {
      return absl::InvalidArgumentError(absl::StrCat("BvhFromClip: the layout's joint '",
                                                     joint.name, "' (index ", j,
                                                     ") is not in the clip"));
    }
    if (joint.name != skeleton.names[j]) {
      return absl::InvalidArgumentError(absl::StrCat("BvhFromClip: joint ", j, " is '",
                                                     skeleton.names[j], "' in the clip but '",
                                                     joint.name, "' in the layout"));
    }
    if (joint.parent != skeleton.parents[j]) {
      return absl::InvalidArgumentError(absl::StrCat(
          "BvhFromClip: joint '", joint.name, "' has parent ", skeleton.parents[j],
          " in the clip but ", joint.parent, " in the layout"));
    }
  }
  return absl::OkStatus();
}

// Euler angles need an order of three distinct axes; no rotation channels means the joint
// cannot rotate.
absl::Status CheckRotationChannels(const BvhJoint& joint) {
  const std::vector<int> axes = RotationAxes(joint);
  if (axes.empty()) return absl::OkStatus();
  const bool distinct = axes.size() == 3 && axes[0] != axes[1] && axes[1] != axes[2] &&
                        axes[0] != axes[2];
  if (distinct) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrCat(
      "BvhFromClip: joint '", joint.name, "' has rotation channels '", AxisLetters(axes),
      "' in the layout; a rotation can be written only to none or to three distinct axes"));
}

double RotationAngle(const Quat& q) { return 2 * std::atan2(q.vec().norm(), std::abs(q.w())); }

}  // namespace

Clip SubClip(const Clip& clip, int from, int to) {
  Clip out;
  out.skeleton = clip.skeleton;
  out.frame_rate = clip.frame_rate;
  out.num_frames = to - from;
  const std::size_t joints = clip.num_joints();
  out.rotations.assign(clip.rotations.begin() + from * joints, clip.rotations.begin() + to * joints);
  out.translations.assign(clip.translations.begin() + from * joints, clip.translations.begin() + to * joints);
  return out;
}

Clip RestClip(const Skeleton& skeleton, int frames, double frame_rate) {
  Clip clip;
  clip.skeleton = skeleton;
  clip.frame_rate = frame_rate;
  clip.num_frames = frames;
  clip.rotations.assign(static_cast<std::size_t>(frames) * skeleton.num_joints(),
                        Quat::Identity());
  clip.translations.reserve(clip.rotations.size());
  for (int f = 0; f < frames; ++f) {
    clip.translations.insert(clip.translations.end(), skeleton.offsets.begin(),
                             skeleton.offsets.end());
  }
  return clip;
}

absl::StatusOr<Clip> ClipFromBvh(const Bvh& bvh) {
  if (absl::Status status = CheckHierarchy(bvh); !status.ok()) return status;
  if (absl::Status status = CheckMotion(bvh); !status.ok()) return status;
  return ClipFromCheckedBvh(bvh, SkeletonFromBvh(bvh));
}

Clip ClipFromCheckedBvh(const Bvh& bvh, const Skeleton& skeleton) {
  Clip clip = RestClip(skeleton, bvh.num_frames(), 1 / bvh.frame_time);
  const ChannelPlan plan(bvh);
  for (int f = 0; f < clip.num_frames; ++f)
    plan.DecodeFrame(bvh.motion.row(f).data(), skeleton.offsets.data(), &clip.rotation(f, 0), &clip.translation(f, 0));
  return clip;
}

ChannelPlan::ChannelPlan(const Bvh& layout) {
  for (const BvhJoint& joint : layout.joints) {
    Joint& j = joints_.emplace_back();
    j.name = joint.name;
    j.channels = joint.channels;
    j.first = channels_;
    channels_ += static_cast<int>(joint.channels.size());
    const std::vector<int> axes = RotationAxes(joint);
    j.rotates = !axes.empty();
    if (axes.size() == 3) j.order = {axes[0], axes[1], axes[2]};
    orders_.push_back(j.order);
    j.rotations_begin = static_cast<int>(rotation_values_.size());
    for (std::size_t c = 0; c < joint.channels.size(); ++c) {
      const Channel channel = joint.channels[c];
      const int value = j.first + static_cast<int>(c);
      if (IsRotation(channel)) {
        rotation_values_.push_back(value);
        rotation_axes_.push_back(static_cast<unsigned char>(Axis(channel)));
      } else {
        j.positioned[Axis(channel)] = true;
        j.position_value[Axis(channel)] = value;
      }
    }
    j.rotations_end = static_cast<int>(rotation_values_.size());
  }
}

void ChannelPlan::DecodeFrame(const double* values, const Vec3* offsets, Quat* rotations, Vec3* translations) const {
  // Each rotation channel is the quaternion (cos(a / 2), sin(a / 2) axis); the half angles
  // of a round of joints go to one batched sine and cosine (on the stack for rounds of up to
  // kJoints joints of three rotation channels, as files and the wire have them). The
  // channels' places and axes were read once, by the constructor.
  constexpr std::size_t kJoints = 64;
  absl::InlinedVector<double, 3 * kJoints> half, sin, cos;
  for (std::size_t first = 0; first < joints_.size(); first += kJoints) {
    const std::size_t end = std::min(joints_.size(), first + kJoints);
    const int begin = joints_[first].rotations_begin;
    const std::size_t count = static_cast<std::size_t>(joints_[end - 1].rotations_end - begin);
    half.resize(count);
    sin.resize(count);
    cos.resize(count);
    for (std::size_t i = 0; i < count; ++i) half[i] = 0.5 * (values[rotation_values_[begin + i]] * kRadiansPerDegree);
    SinCosMany(static_cast<int>(count), half.data(), sin.data(), cos.data());
    for (std::size_t j = first; j < end; ++j) {
      const Joint& joint = joints_[j];
      // The rotation so far times (cos, sin about one axis), the Hamilton product written out
      // for each axis (kept in registers: Eigen's product through an indexed store stalled).
      double w = 1, x = 0, y = 0, z = 0;
      for (int r = joint.rotations_begin; r < joint.rotations_end; ++r) {
        const double co = cos[r - begin], si = sin[r - begin];
        const double w0 = w, x0 = x, y0 = y, z0 = z;
        switch (rotation_axes_[r]) {
          case 0:
            w = w0 * co - x0 * si, x = x0 * co + w0 * si, y = y0 * co + z0 * si, z = z0 * co - y0 * si;
            break;
          case 1:
            w = w0 * co - y0 * si, x = x0 * co - z0 * si, y = y0 * co + w0 * si, z = z0 * co + x0 * si;
            break;
          default:
            w = w0 * co - z0 * si, x = x0 * co + y0 * si, y = y0 * co - x0 * si, z = z0 * co + w0 * si;
        }
      }
      rotations[j] = Quat(w, x, y, z).normalized();
      // The offset, with the position channels the joint has in its place.
      const std::array<int, 3>& position = joint.position_value;
      translations[j] = Vec3(position[0] >= 0 ? values[position[0]] : offsets[j][0],
                             position[1] >= 0 ? values[position[1]] : offsets[j][1],
                             position[2] >= 0 ? values[position[2]] : offsets[j][2]);
    }
  }
}

absl::Status ChannelPlan::EncodeFrame(const Quat* rotations, const Vec3* translations, const Vec3* offsets, int frame,
                                      bool continuous, Vec3* angles, double* values) const {
  // Euler angles follow the previous frame's, so each curve stays continuous: every joint's at
  // once (the atan2s batched; a joint without rotation channels gets angles it never writes).
  EulerFromQuats(static_cast<int>(joints_.size()), rotations, orders_.data(), continuous ? angles : nullptr, angles);
  for (std::size_t j = 0; j < joints_.size(); ++j) {
    const Joint& joint = joints_[j];
    // The layout has no channel for some of the joint's motion: refuse if the frame moves it there.
    if (!joint.rotates && RotationAngle(rotations[j]) > kDropTolerance) {
      return absl::InvalidArgumentError(absl::StrCat(
          "BvhFromClip: joint '", joint.name, "' has no rotation channels in the layout but ",
          "rotates by ", RotationAngle(rotations[j]) / kRadiansPerDegree, " degrees in frame ", frame));
    }
    for (int axis = 0; axis < 3; ++axis) {
      const double moved = std::abs(translations[j][axis] - offsets[j][axis]);
      if (!joint.positioned[axis] && moved > kDropTolerance * std::max(1.0, std::abs(offsets[j][axis]))) {
        return absl::InvalidArgumentError(absl::StrCat(
            "BvhFromClip: joint '", joint.name, "' has no ", AxisLetter(axis),
            "position channel in the layout but moves ", moved, " from its offset in frame ", frame));
      }
    }
    int rotation_index = 0;
    for (std::size_t c = 0; c < joint.channels.size(); ++c) {
      const Channel channel = joint.channels[c];
      values[joint.first + c] = IsRotation(channel) ? angles[j][rotation_index++] / kRadiansPerDegree
                                                    : translations[j][Axis(channel)];
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<Bvh> BvhFromClip(const Clip& clip, const Bvh& layout) {
  if (absl::Status status = CheckClip(clip); !status.ok()) return status;
  if (absl::Status status = CheckLayoutMatches(clip, layout); !status.ok()) return status;
  for (int j = 0; j < clip.num_joints(); ++j) {
    const BvhJoint& joint = layout.joints[j];
    if (absl::Status status = CheckRotationChannels(joint); !status.ok()) return status;
    if (absl::Status status = CheckPositionChannels(joint, "BvhFromClip"); !status.ok()) {
      return status;
    }
  }

  Bvh bvh;
  bvh.frame_time = 1 / clip.frame_rate;
  for (int j = 0; j < clip.num_joints(); ++j) {
    BvhJoint joint = layout.joints[j];
    joint.offset = clip.skeleton.offsets[j];
    joint.has_end_site = clip.skeleton.has_end_site[j];
    joint.end_site_offset = joint.has_end_site ? clip.skeleton.end_sites[j] : Vec3::Zero();
    bvh.joints.push_back(joint);
  }
  const ChannelPlan plan(bvh);
  bvh.motion.resize(clip.num_frames, plan.num_channels());
  std::vector<Vec3> angles(clip.num_joints(), Vec3::Zero());
  for (int f = 0; f < clip.num_frames; ++f) {
    const absl::Status status = plan.EncodeFrame(&clip.rotation(f, 0), &clip.translation(f, 0), clip.skeleton.offsets.data(),
                                                 f, f > 0, angles.data(), bvh.motion.row(f).data());
    if (!status.ok()) return status;
  }
  return bvh;
}

void FramePositions(const Clip& clip, int frame, const std::vector<int>& joints, Quat* world_rotations,
                    Vec3* world_positions) {
  const std::size_t row = static_cast<std::size_t>(frame) * clip.num_joints();
  ForwardKinematics(clip.skeleton, joints, &clip.rotations[row], &clip.translations[row], world_rotations,
                    world_positions);
}

std::vector<Vec3> WorldPositions(const Clip& clip) {
  const int joints = clip.num_joints();
  std::vector<Vec3> positions(static_cast<std::size_t>(clip.num_frames) * joints);
#pragma omp parallel if (clip.num_frames >= kMinFramesToParallelise)
  {
    std::vector<Quat> world_rotations(joints);  // per thread: FK's scratch output
#pragma omp for schedule(static)
    for (int f = 0; f < clip.num_frames; ++f) {
      const std::size_t first = static_cast<std::size_t>(f) * joints;
      ForwardKinematics(clip.skeleton, &clip.rotations[first], &clip.translations[first],
                        world_rotations.data(), &positions[first]);
    }
  }
  return positions;
}

Clip Resample(const Clip& clip, double frame_rate) {
  assert(frame_rate > 0 && std::isfinite(frame_rate));
  if (frame_rate == clip.frame_rate) return clip;
  const int joints = clip.num_joints();
  Clip out = RestClip(clip.skeleton, 0, frame_rate);
  if (clip.num_frames == 0) return out;

  const double last_time = (clip.num_frames - 1) / clip.frame_rate;
  out.num_frames = static_cast<int>(std::floor((last_time + 1e-9) * frame_rate)) + 1;
  out.rotations.resize(static_cast<std::size_t>(out.num_frames) * joints);
  out.translations.resize(out.rotations.size());
  for (int i = 0; i < out.num_frames; ++i) {
    // Position in source frames. Snap to a source frame when within rounding of one, so that
    // frames common to both rates are copied exactly rather than interpolated at 1 - 1e-16.
    double source = i * clip.frame_rate / frame_rate;
    if (std::abs(source - std::round(source)) < 1e-9) source = std::round(source);
    const int f0 = std::min(static_cast<int>(std::floor(source)), clip.num_frames - 1);
    const int f1 = std::min(f0 + 1, clip.num_frames - 1);
    const double alpha = source - f0;
    for (int j = 0; j < joints; ++j) {
      const Quat& q0 = clip.rotation(f0, j);
      if (alpha == 0) {
        out.rotation(i, j) = q0;
        out.translation(i, j) = clip.translation(f0, j);
        continue;
      }
      // slerp between q0 and whichever sign of q1 is nearer: the short way round.
      out.rotation(i, j) = q0.slerp(alpha, QuatCloseTo(clip.rotation(f1, j), q0)).normalized();
      out.translation(i, j) =
          (1 - alpha) * clip.translation(f0, j) + alpha * clip.translation(f1, j);
    }
  }
  return out;
}

Bvh ZxyBvhLayout(const Skeleton& skeleton, const std::vector<bool>& positioned, double frame_rate) {
  Bvh bvh;
  bvh.frame_time = 1 / frame_rate;
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    BvhJoint joint;
    joint.name = skeleton.names[j];
    joint.parent = skeleton.parents[j];
    joint.offset = skeleton.offsets[j];
    joint.has_end_site = skeleton.has_end_site[j];
    joint.end_site_offset = skeleton.end_sites[j];
    if (positioned[j]) joint.channels = {Channel::kXposition, Channel::kYposition, Channel::kZposition};
    for (Channel c : {Channel::kZrotation, Channel::kXrotation, Channel::kYrotation}) joint.channels.push_back(c);
    bvh.joints.push_back(std::move(joint));
  }
  return bvh;
}

Skeleton SkeletonFromBvh(const Bvh& bvh) {
  Skeleton skeleton;
  for (const BvhJoint& joint : bvh.joints) {
    skeleton.names.push_back(joint.name);
    skeleton.parents.push_back(joint.parent);
    skeleton.offsets.push_back(joint.offset);
    skeleton.has_end_site.push_back(joint.has_end_site);
    skeleton.end_sites.push_back(joint.has_end_site ? joint.end_site_offset : Vec3::Zero());
  }
  return skeleton;
}

}  // namespace motionstyle
