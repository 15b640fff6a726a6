// The channel layout frames travel in on the wire, and the conversions between wire frames
// (BVH channel values, proto Frames) and the engine's clips.
//
// A layout is a Bvh without motion: joints, parents, offsets and each joint's channels.
// The model's default layout puts Xposition Yposition Zposition Zrotation Xrotation
// Yrotation on the trajectory joint (the pelvis) and on its ancestors (a static
// "joint_Root"), and Zrotation Xrotation Yrotation on every other joint: the pelvis carries
// the root's motion, so it needs position channels, and ZXY is the order the bundled data's
// exporter writes. A client whose engine uses another layout sends it in the config.
#pragma once

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "motionstyle/bvh.h"
#include "motionstyle/clip.h"
#include "motionstyle/feature_layout.h"
#include "motionstyle/frame_format.h"
#include "motionstyle/stream_stylizer.h"
#include "motionstyle/v1/style_service.pb.h"
#include "skeleton_wire.h"

namespace motionstyle::server {

// A client's layout (the config's input_skeleton): either the model's joints (names and
// parents in order, offsets optional: the model's by default) or any other rig, whose every
// joint must give its offset and which the stream retargets (model_rig.h). Channels from the
// message (names as BVH writes them; a joint's rotation channels are none or all three
// axes). INVALID_ARGUMENT naming the joint.
struct InputLayout {
  Bvh layout;
  bool model_skeleton = false;
};
absl::StatusOr<InputLayout> LayoutFromProto(const v1::Skeleton& skeleton, const FeatureLayout& model);

// Values per frame in `layout`.
int ChannelsPerFrame(const Bvh& layout);

// The clip (at `frame_rate`) of wire frames in `layout`. A count of 0 with values means
// "as many frames as the values make". INVALID_ARGUMENT when the value count is not
// count x channels ("expected N values per frame (J joints, N channels), got M values for
// C frames"), when a value is not finite (naming frame, joint and channel), or for what
// ClipFromBvh refuses.
absl::StatusOr<Clip> ClipFromFrames(const Bvh& layout, double frame_rate, const v1::Frames& frames);

// ClipFromFrames for one stream's messages, in the stream's frame format (frame_format.h):
// the layout is copied and checked once, and each message is decoded into the same clip (no
// allocation once it has grown). The errors are ClipFromFrames', with the format's value
// names ("rotation w") and, in quaternions, a quaternion whose norm is not 1 refused.
class FrameDecoder {
 public:
  // INVALID_ARGUMENT for a layout ClipFromBvh refuses.
  static absl::StatusOr<FrameDecoder> Create(Bvh layout, double frame_rate,
                                             FrameFormat format = FrameFormat::kChannels);
  // The message's frames, valid until the next call.
  absl::StatusOr<const Clip*> Decode(const v1::Frames& frames);

 private:
  FrameDecoder(const Bvh& layout, Skeleton skeleton, double frame_rate, FrameFormat format);
  FrameCodec codec_;
  Clip clip_;
};

// Converts stylised frames to values in a stream's layout and frame format, each frame's
// Euler angles (or quaternion signs) continuous with the previous frame's over the whole stream.
class FrameEncoder {
 public:
  // `skeleton` is the stream's (its offsets go into the output), `layout` its channels, as
  // LayoutFromProto checked them (each channel at most once, rotations on all three axes or
  // none: what FrameCodec::Encode needs).
  FrameEncoder(Skeleton skeleton, const Bvh& layout, FrameFormat format = FrameFormat::kChannels);

  // Appends one v1::OutputFrame per frame to `out`, numbered from the count converted so
  // far. Errors (naming the joint) when the layout cannot hold a frame's motion.
  absl::Status Encode(const std::vector<StreamFrame>& frames,
                      google::protobuf::RepeatedPtrField<v1::OutputFrame>* out);

  long frames_encoded() const { return next_index_; }

 private:
  FrameCodec codec_;
  std::vector<Vec3> offsets_;
  // Per joint: the layout has no position channel for it, so its translation is the offset
  // (the stylizer may keep the model's offsets where the client's skeleton has others).
  std::vector<bool> offset_only_;
  std::vector<Vec3> translations_;  // scratch: a frame's translations with those offsets
  long next_index_ = 0;
};

}  // namespace motionstyle::server
