// The protocol's skeleton, rig options, stances and frame formats <-> the engine's types, both
// ways: the one conversion the server and the client share.
#pragma once

#include "absl/status/statusor.h"
#include "motionstyle/bvh.h"
#include "motionstyle/frame_format.h"
#include "motionstyle/rig.h"
#include "motionstyle/stylizer.h"
#include "motionstyle/v1/style_service.pb.h"

namespace motionstyle {

// The hierarchy of `bvh` as the protocol's Skeleton: names, parents, offsets and channel
// names in file order (End Sites are not part of the protocol's skeleton).
v1::Skeleton SkeletonProtoFromBvh(const Bvh& bvh);

// A BVH layout (no motion) from the protocol's Skeleton. Each joint's channels are known
// names, each at most once, rotations none or all three; its offset has 3 values, or none
// when `default_offsets` gives one for it (the model's). INVALID_ARGUMENT naming the joint,
// or for a hierarchy ClipFromBvh refuses (checked with one frame of zeros).
absl::StatusOr<Bvh> BvhLayoutFromProto(const v1::Skeleton& skeleton, double frame_rate,
                                       const Bvh* default_offsets = nullptr);

// The protocol's rig options as FindRig's ("" means auto).
RigOptions RigOptionsFromProto(const v1::RigOptions& options);
v1::RigOptions RigOptionsToProto(const RigOptions& options);

// A style's stance (WeightedStyle::stance) on the wire; INVALID_ARGUMENT for a value the
// protocol does not define (naming the three).
absl::StatusOr<Stance> StanceFromProto(int stance);
v1::Stance StanceToProto(Stance stance);

// A stream's frame format (frame_format.h) on the wire; INVALID_ARGUMENT for a value the
// protocol does not define (naming the two).
absl::StatusOr<FrameFormat> FrameFormatFromProto(int format);
v1::FrameFormat FrameFormatToProto(FrameFormat format);

}  // namespace motionstyle
