// A frame as flat values on a channel layout, in one of two formats, and back: the
// conversion a stream's messages go through on both ends (server and client).
//
// kChannels is a BVH motion row: every channel of every joint in file order, rotations as
// Euler angles in degrees (ChannelPlan). kQuaternions is what a game engine holds: per joint
// in layout order, its local translation x y z when the layout gives it any position channel,
// then its local rotation as a unit quaternion x y z w when it has rotation channels; a joint
// with neither has no values. The default model layout (the root and the pelvis positioned
// and rotating, 20 more joints rotating) is 2 * 7 + 20 * 4 = 94 values a frame in
// quaternions against 72 channels. No sines, cosines or atan2s either way: a stream in
// quaternions costs the server less (bench/RESULTS.md, issue 12).
#pragma once

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "motionstyle/bvh.h"
#include "motionstyle/clip.h"
#include "motionstyle/rotation.h"

namespace motionstyle {

enum class FrameFormat { kChannels, kQuaternions };

// "channels" / "quaternions".
const char* FrameFormatName(FrameFormat format);

// One layout's frames in one format. Decode is const; Encode keeps each joint's last Euler
// angles or quaternion so that a clip's or a stream's curves stay continuous (no 360-degree
// jumps, no quaternion sign flips), so use one FrameCodec per clip or stream.
class FrameCodec {
 public:
  // The layout must pass ClipFromBvh's hierarchy checks; Encode also needs BvhFromClip's
  // (rotation channels none or three distinct axes, at most one position channel an axis).
  FrameCodec(const Bvh& layout, FrameFormat format);

  FrameFormat format() const { return format_; }
  int num_joints() const { return plan_.num_joints(); }
  int values_per_frame() const { return values_per_frame_; }

  // OK when Decode can read the frame: every value finite and, in quaternions, every
  // quaternion's norm within 1 % of 1 (a zero or garbage quaternion is not a rotation).
  // INVALID_ARGUMENT naming the value: "value 190 (frame 2, joint 'Hips' rotation w) is nan:
  // values must be finite", where 190 is `first_index` plus the value's place in the frame.
  absl::Status CheckFrame(const double* values, int frame, long first_index) const;

  // One frame (values_per_frame() values that passed CheckFrame) into num_joints() rotations
  // and translations: as ClipFromBvh reads a BVH row in kChannels; in kQuaternions each
  // quaternion normalised, a joint without rotation values the identity, a joint without
  // position values at its offset.
  void Decode(const double* values, const Vec3* offsets, Quat* rotations, Vec3* translations) const;

  // One frame into values_per_frame() values, continuous with the previous Encode's frame.
  // INVALID_ARGUMENT, naming the joint and `frame`, for motion the layout has no values for
  // (BvhFromClip's rule: a joint without rotation channels that rotates, a translation off
  // the offset on an axis without a position channel: in kQuaternions, a joint without any).
  absl::Status Encode(const Quat* rotations, const Vec3* translations, const Vec3* offsets, int frame,
                      double* values);

  // For messages: the name of value `column` of a frame, e.g. "Zrotation" or "rotation w",
  // and the joint it belongs to.
  std::string ValueName(int column) const;
  int JointOfValue(int column) const;

 private:
  struct Joint {
    int first = 0;            // its first value in the format
    bool positioned = false;  // has any position channel (kQuaternions sends x y z)
    bool rotates = false;     // has rotation channels (kQuaternions sends x y z w)
  };
  FrameFormat format_;
  ChannelPlan plan_;
  std::vector<Joint> joints_;
  int values_per_frame_ = 0;
  bool started_ = false;        // Encode has written a frame
  std::vector<Vec3> angles_;    // kChannels: the last frame's Euler angles
  std::vector<Quat> previous_;  // kQuaternions: the last frame's quaternions as sent
};

}  // namespace motionstyle
