// A clip: a skeleton moving over time as local rotations and translations.
//
// This is the engine's motion type between the BVH layer and the features. Every joint has a
// rotation and a translation per frame; a joint without position channels keeps its offset.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "motionstyle/bvh.h"
#include "motionstyle/rotation.h"
#include "motionstyle/skeleton.h"

namespace motionstyle {

struct Clip {
  Skeleton skeleton;
  double frame_rate = 30;                 // frames per second
  int num_frames = 0;
  std::vector<Quat> rotations;            // num_frames * num_joints, frame-major, local
  std::vector<Vec3> translations;         // num_frames * num_joints, frame-major, local

  int num_joints() const { return skeleton.num_joints(); }
  Quat& rotation(int frame, int joint) { return rotations[Index(frame, joint)]; }
  const Quat& rotation(int frame, int joint) const { return rotations[Index(frame, joint)]; }
  Vec3& translation(int frame, int joint) { return translations[Index(frame, joint)]; }
  const Vec3& translation(int frame, int joint) const { return translations[Index(frame, joint)]; }

 private:
  std::size_t Index(int frame, int joint) const {
    return static_cast<std::size_t>(frame) * skeleton.names.size() + joint;
  }
};

// A clip with `frames` frames of the rest pose (identity rotations, offsets as translations).
Clip RestClip(const Skeleton& skeleton, int frames, double frame_rate);

// Frames [from, to) of `clip` (0 <= from <= to <= clip.num_frames).
Clip SubClip(const Clip& clip, int from, int to);

// The skeleton a BVH hierarchy describes (names, parents, offsets, End Sites).
Skeleton SkeletonFromBvh(const Bvh& bvh);

// A BVH hierarchy (no motion) for `skeleton`: Zrotation Xrotation Yrotation on every joint,
// preceded by Xposition Yposition Zposition on the joints where `positioned` is true.
Bvh ZxyBvhLayout(const Skeleton& skeleton, const std::vector<bool>& positioned, double frame_rate);

// Rotations and translations from a parsed BVH. A joint's rotation is the product of its
// rotation channels in file order; its translation is its position channels where it has them
// (BVH exporters write absolute local positions there) and its offset otherwise. Errors
// (INVALID_ARGUMENT, naming the joint) for what a Clip cannot hold: no joints, a first joint
// that is not the root or a parent that does not precede its child, a repeated joint name,
// two position channels on one axis, non-finite values, a channel count that disagrees with
// the motion, or a frame time that is not positive.
absl::StatusOr<Clip> ClipFromBvh(const Bvh& bvh);

// ClipFromBvh's conversion alone, for motion whose hierarchy and values were checked before
// (a stream's frames in a layout checked when it opened): `skeleton` is SkeletonFromBvh(bvh),
// the motion has TotalChannels columns of finite values and the frame time is positive.
Clip ClipFromCheckedBvh(const Bvh& bvh, const Skeleton& skeleton);

// One BVH hierarchy's channels read once, for converting frames in it one at a time (a
// stream's messages): what ClipFromCheckedBvh and BvhFromClip do for each frame, with no
// allocation. The layout's joints and channels are copied; its motion is not read.
class ChannelPlan {
 public:
  explicit ChannelPlan(const Bvh& layout);

  int num_joints() const { return static_cast<int>(joints_.size()); }
  int num_channels() const { return channels_; }
  // For messages about a value: the joint's name, its first value among a frame's, and its
  // channel `c` (0 <= c < its channel count).
  const std::string& joint_name(int joint) const { return joints_[joint].name; }
  int first_channel(int joint) const { return joints_[joint].first; }
  Channel channel(int joint, int c) const { return joints_[joint].channels[c]; }

  // One frame from its num_channels() finite values, as ClipFromBvh reads it: each joint's
  // rotation is the product of its rotation channels in file order, its translation its
  // position channels where it has them and `offsets` (num_joints()) otherwise.
  void DecodeFrame(const double* values, const Vec3* offsets, Quat* rotations, Vec3* translations) const;

  // One frame's num_channels() values, as BvhFromClip writes them; the layout must pass
  // BvhFromClip's checks (rotation channels none or three distinct axes, at most one position
  // channel per axis). `angles` (num_joints()) are the previous frame's Euler angles, which the
  // new ones stay continuous with when `continuous` (no 360-degree jumps, no flipped
  // solution), and are updated. INVALID_ARGUMENT, naming the joint and `frame`, for motion the
  // layout has no channel for (BvhFromClip's rule; translations compared with `offsets`).
  absl::Status EncodeFrame(const Quat* rotations, const Vec3* translations, const Vec3* offsets, int frame,
                           bool continuous, Vec3* angles, double* values) const;

 private:
  struct Joint {
    std::string name;
    std::vector<Channel> channels;
    int first = 0;                 // its first value among the frame's
    bool rotates = false;          // has rotation channels
    EulerOrder order = {0, 1, 2};  // their axes when it does
    std::array<bool, 3> positioned = {false, false, false};
    // DecodeFrame's reading of it: its rotation channels are rotation_values_ and
    // rotation_axes_ [rotations_begin, rotations_end); the value of each position axis, -1 for
    // none (the last channel of an axis when a file repeats one).
    int rotations_begin = 0, rotations_end = 0;
    std::array<int, 3> position_value = {-1, -1, -1};
  };
  std::vector<Joint> joints_;
  std::vector<int> rotation_values_;       // every rotation channel's value, in frame order
  std::vector<unsigned char> rotation_axes_;  // and its axis
  std::vector<EulerOrder> orders_;  // each joint's order (EulerFromQuats' argument)
  int channels_ = 0;
};

// BVH of `clip` with the channel layout of `layout` (same joint names and parents, in the same
// order): Euler angles are decomposed in each joint's channel order, continuous over time;
// offsets and End Sites come from clip.skeleton. A joint with rotation channels must have all
// three distinct axes. Motion the layout has no channel for (a rotation of more than 1e-6
// rad on a joint without rotation channels, a translation off the offset on an axis without a
// position channel) is an error rather than silently lost. Errors name the joint.
absl::StatusOr<Bvh> BvhFromClip(const Clip& clip, const Bvh& layout);

// World positions of every joint in every frame: num_frames * num_joints, frame-major.
std::vector<Vec3> WorldPositions(const Clip& clip);

// World rotations and positions of `joints` (skeleton.h's WithAncestors: ascending, parents
// included) in frame `frame`, into arrays of num_joints entries; the other entries are left
// as they were. For reading a few joints of a large rig.
void FramePositions(const Clip& clip, int frame, const std::vector<int>& joints, Quat* world_rotations,
                    Vec3* world_positions);

// Whole frames in `seconds` at `frame_rate`, rounded, at least 1 (windows and steps given in
// seconds).
inline int FramesIn(double seconds, double frame_rate) {
  return std::max(1, static_cast<int>(std::lround(seconds * frame_rate)));
}

// True when two frame rates are one (within 1e-6 relative: "0.0333333" in a file is 30).
inline bool SameFrameRate(double a, double b) { return std::abs(a - b) <= 1e-6 * std::abs(b); }

// The clip resampled to `frame_rate` (slerp of rotations, linear translations), covering the
// same duration: frame i of the result is at time i / frame_rate, for every such time not past
// the last frame (to within 1e-9 s). `frame_rate` must be positive; an equal rate returns an
// exact copy.
Clip Resample(const Clip& clip, double frame_rate);

}  // namespace motionstyle
