// Frames as the protocol carries them (flat BVH channel values, or translations and
// quaternions: frame_format.h) and BVH files, both ways.
//
// The service speaks in channel values: per frame, every channel of every joint in the
// skeleton's channel order. A client reads a BVH file, sends its motion rows as they are
// (when the layout is the model's) or names its layout in the config's input_skeleton, and
// writes the output frames back into a BVH with the input's hierarchy.
#pragma once

#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "motionstyle/bvh.h"
#include "motionstyle/frame_format.h"
#include "motionstyle/v1/style_service.pb.h"
#include "skeleton_wire.h"

namespace motionstyle {

// True when `bvh` has exactly the joints (names, parents) and channels (names, order) of
// `skeleton`, i.e. its motion rows can be sent without an input_skeleton. Offsets are not
// compared (the server uses the model's).
bool SameChannelLayout(const v1::Skeleton& skeleton, const Bvh& bvh);

// Appends rows [first, first + count) of bvh.motion to `frames` (values and count).
// Requires 0 <= first, first + count <= bvh.num_frames().
void AppendFrames(const Bvh& bvh, int first, int count, v1::Frames* frames);

// A BVH with the hierarchy of `layout` and `num_frames` frames of motion taken from
// `values` (num_frames * layout.num_channels() values, frame-major) at `frame_time` seconds
// per frame. INVALID_ARGUMENT when the value count is not num_frames times the layout's
// channels ("expected E values, got G") or frame_time <= 0.
absl::StatusOr<Bvh> BvhFromChannelValues(const Bvh& layout, const std::vector<double>& values,
                                         int num_frames, double frame_time);

// The motion of `bvh` as flat values in `format`, frame-major (kChannels: the motion rows as
// they are). Errors for what ClipFromBvh or BvhFromClip refuse (naming the joint).
absl::StatusOr<std::vector<double>> FrameValuesFromBvh(const Bvh& bvh, FrameFormat format);

// BvhFromChannelValues for values in `format`: kQuaternions are converted to the layout's
// channels (Euler angles continuous over the clip). Errors as BvhFromChannelValues', or for a
// value FrameCodec::CheckFrame refuses.
absl::StatusOr<Bvh> BvhFromFrameValues(const Bvh& layout, const std::vector<double>& values, int num_frames,
                                       double frame_time, FrameFormat format);

}  // namespace motionstyle
