#include "motionstyle/channel_frames.h"

#include <string>

#include "absl/strings/str_cat.h"

namespace motionstyle {

bool SameChannelLayout(const v1::Skeleton& skeleton, const Bvh& bvh) {
  if (skeleton.joints_size() != static_cast<int>(bvh.joints.size())) return false;
  for (int j = 0; j < skeleton.joints_size(); ++j) {
    const v1::Joint& a = skeleton.joints(j);
    const BvhJoint& b = bvh.joints[j];
    if (a.name() != b.name || a.parent() != b.parent) return false;
    if (a.channels_size() != static_cast<int>(b.channels.size())) return false;
    for (int c = 0; c < a.channels_size(); ++c) {
      if (a.channels(c) != ChannelName(b.channels[c])) return false;
    }
  }
  return true;
}

void AppendFrames(const Bvh& bvh, int first, int count, v1::Frames* frames) {
  const double* begin = bvh.motion.data() + static_cast<std::size_t>(first) * bvh.num_channels();
  frames->mutable_values()->Add(begin, begin + static_cast<std::size_t>(count) * bvh.num_channels());
  frames->set_count(frames->count() + count);
}

absl::StatusOr<Bvh> BvhFromChannelValues(const Bvh& layout, const std::vector<double>& values,
                                         int num_frames, double frame_time) {
  if (!(frame_time > 0)) return absl::InvalidArgumentError(absl::StrCat("frame time ", frame_time, " is not positive"));
  const std::size_t expected = static_cast<std::size_t>(num_frames) * layout.num_channels();
  if (num_frames < 0 || values.size() != expected) {
    return absl::InvalidArgumentError(absl::StrCat("channel values: expected ", expected, " values (", num_frames,
                                                   " frames x ", layout.num_channels(), " channels), got ",
                                                   values.size()));
  }
  Bvh bvh;
  bvh.joints = layout.joints;
  bvh.frame_time = frame_time;
  bvh.motion.resize(num_frames, layout.num_channels());
  std::copy(values.begin(), values.end(), bvh.motion.data());
  return bvh;
}

absl::StatusOr<std::vector<double>> FrameValuesFromBvh(const Bvh& bvh, FrameFormat format) {
  if (format == FrameFormat::kChannels) return std::vector<double>(bvh.motion.data(), bvh.motion.data() + bvh.motion.size());
  auto clip = ClipFromBvh(bvh);
  if (!clip.ok()) return clip.status();
  FrameCodec codec(bvh, format);
  std::vector<double> values(static_cast<std::size_t>(clip->num_frames) * codec.values_per_frame());
  for (int f = 0; f < clip->num_frames; ++f)
    if (absl::Status status = codec.Encode(&clip->rotation(f, 0), &clip->translation(f, 0),
                                           clip->skeleton.offsets.data(), f,
                                           values.data() + static_cast<std::size_t>(f) * codec.values_per_frame());
        !status.ok())
      return status;
  return values;
}

absl::StatusOr<Bvh> BvhFromFrameValues(const Bvh& layout, const std::vector<double>& values, int num_frames,
                                       double frame_time, FrameFormat format) {
  if (format == FrameFormat::kChannels) return BvhFromChannelValues(layout, values, num_frames, frame_time);
  if (!(frame_time > 0)) return absl::InvalidArgumentError(absl::StrCat("frame time ", frame_time, " is not positive"));
  FrameCodec codec(layout, format);
  const int per_frame = codec.values_per_frame();
  if (num_frames < 0 || values.size() != static_cast<std::size_t>(num_frames) * per_frame)
    return absl::InvalidArgumentError(absl::StrCat("frame values: expected ", static_cast<long>(num_frames) * per_frame,
                                                   " values (", num_frames, " frames x ", per_frame, " values in ",
                                                   FrameFormatName(format), "), got ", values.size()));
  Clip clip = RestClip(SkeletonFromBvh(layout), num_frames, 1 / frame_time);
  for (int f = 0; f < num_frames; ++f) {
    const double* frame = values.data() + static_cast<std::size_t>(f) * per_frame;
    if (absl::Status checked = codec.CheckFrame(frame, f, static_cast<long>(f) * per_frame); !checked.ok())
      return checked;
    codec.Decode(frame, clip.skeleton.offsets.data(), &clip.rotation(f, 0), &clip.translation(f, 0));
  }
  auto bvh = BvhFromClip(clip, layout);
  if (!bvh.ok()) return bvh.status();
  bvh->frame_time = frame_time;
  return bvh;
}

}  // namespace motionstyle
