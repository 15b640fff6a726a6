#include "channel_layout.h"

#include <utility>

#include "absl/strings/str_cat.h"

namespace motionstyle::server {

absl::StatusOr<InputLayout> LayoutFromProto(const v1::Skeleton& skeleton, const FeatureLayout& model) {
  Skeleton named;
  for (const v1::Joint& joint : skeleton.joints()) {
    named.names.push_back(joint.name());
    named.parents.push_back(joint.parent());
  }
  InputLayout input;
  input.model_skeleton = DescribeSkeletonMismatch(model, named).empty();
  const Bvh model_layout = DefaultChannelLayout(model);
  auto layout = BvhLayoutFromProto(skeleton, model.frame_rate, input.model_skeleton ? &model_layout : nullptr);
  if (!layout.ok()) return layout.status();
  input.layout = *std::move(layout);
  return input;
}

int ChannelsPerFrame(const Bvh& layout) {
  int n = 0;
  for (const BvhJoint& joint : layout.joints) n += static_cast<int>(joint.channels.size());
  return n;
}

absl::StatusOr<Clip> ClipFromFrames(const Bvh& layout, double frame_rate, const v1::Frames& frames) {
  auto decoder = FrameDecoder::Create(layout, frame_rate);
  if (!decoder.ok()) return decoder.status();
  auto clip = decoder->Decode(frames);
  if (!clip.ok()) return clip.status();
  return **clip;
}

absl::StatusOr<FrameDecoder> FrameDecoder::Create(Bvh layout, double frame_rate, FrameFormat format) {
  layout.frame_time = 1 / frame_rate;
  layout.motion.setZero(1, ChannelsPerFrame(layout));
  if (auto checked = ClipFromBvh(layout); !checked.ok()) return checked.status();
  Skeleton skeleton = SkeletonFromBvh(layout);
  return FrameDecoder(layout, std::move(skeleton), frame_rate, format);
}

FrameDecoder::FrameDecoder(const Bvh& layout, Skeleton skeleton, double frame_rate, FrameFormat format)
    : codec_(layout, format), clip_(RestClip(skeleton, 0, frame_rate)) {}

absl::StatusOr<const Clip*> FrameDecoder::Decode(const v1::Frames& frames) {
  const int per_frame = codec_.values_per_frame();
  const long values = frames.values_size();
  const long count = frames.count() > 0 ? frames.count() : (values + per_frame - 1) / per_frame;
  if (values != count * per_frame || values == 0)
    return absl::InvalidArgumentError(absl::StrCat(
        "frames: expected ", per_frame, " values per frame (", codec_.num_joints(), " joints, ", per_frame,
        codec_.format() == FrameFormat::kChannels ? " channels" : " values in quaternions", "), got ", values,
        " values for ", count, count == 1 ? " frame" : " frames"));
  const double* data = frames.values().data();
  for (long f = 0; f < count; ++f)
    if (absl::Status checked = codec_.CheckFrame(data + f * per_frame, static_cast<int>(f), f * per_frame);
        !checked.ok())
      return absl::InvalidArgumentError(absl::StrCat("frames: ", checked.message()));
  const std::size_t J = static_cast<std::size_t>(codec_.num_joints());
  clip_.num_frames = static_cast<int>(count);
  clip_.rotations.resize(count * J);
  clip_.translations.resize(count * J);
  for (int f = 0; f < clip_.num_frames; ++f)
    codec_.Decode(data + static_cast<std::size_t>(f) * per_frame, clip_.skeleton.offsets.data(), &clip_.rotation(f, 0),
                  &clip_.translation(f, 0));
  return &clip_;
}

FrameEncoder::FrameEncoder(Skeleton skeleton, const Bvh& layout, FrameFormat format)
    : codec_(layout, format), offsets_(std::move(skeleton.offsets)) {
  for (const BvhJoint& joint : layout.joints) {
    bool positioned = false;
    for (Channel c : joint.channels) positioned |= !IsRotation(c);
    offset_only_.push_back(!positioned);
  }
}

absl::Status FrameEncoder::Encode(const std::vector<StreamFrame>& frames,
                                  google::protobuf::RepeatedPtrField<v1::OutputFrame>* out) {
  const std::size_t J = offsets_.size();
  const int per_frame = codec_.values_per_frame();
  const int before = out->size();
  for (const StreamFrame& frame : frames) {
    if (frame.rotations.size() != J || frame.translations.size() != J)
      return absl::InternalError("stylised frame has the wrong joint count");
    translations_.assign(frame.translations.begin(), frame.translations.end());
    for (std::size_t j = 0; j < J; ++j)
      if (offset_only_[j]) translations_[j] = offsets_[j];
    v1::OutputFrame* f = out->Add();
    f->mutable_values()->Resize(per_frame, 0.0);
    if (absl::Status status = codec_.Encode(frame.rotations.data(), translations_.data(), offsets_.data(),
                                            static_cast<int>(next_index_), f->mutable_values()->mutable_data());
        !status.ok()) {
      out->DeleteSubrange(before, out->size() - before);  // none of this batch (the stream ends)
      return status;
    }
    f->set_index(next_index_++);
    f->set_source_time(frame.source_time);
  }
  return absl::OkStatus();
}

}  // namespace motionstyle::server
