#include "channel_layout.h"

#include <cmath>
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
  return decoder->Decode(frames);
}

absl::StatusOr<FrameDecoder> FrameDecoder::Create(Bvh layout, double frame_rate) {
  layout.frame_time = 1 / frame_rate;
  layout.motion.setZero(1, ChannelsPerFrame(layout));
  if (auto checked = ClipFromBvh(layout); !checked.ok()) return checked.status();
  Skeleton skeleton = SkeletonFromBvh(layout);
  return FrameDecoder(std::move(layout), std::move(skeleton));
}

FrameDecoder::FrameDecoder(Bvh layout, Skeleton skeleton)
    : bvh_(std::move(layout)), skeleton_(std::move(skeleton)), per_frame_(ChannelsPerFrame(bvh_)) {}

absl::StatusOr<Clip> FrameDecoder::Decode(const v1::Frames& frames) {
  const int per_frame = per_frame_;
  const long values = frames.values_size();
  const long count = frames.count() > 0 ? frames.count() : (values + per_frame - 1) / per_frame;
  if (values != count * per_frame || values == 0)
    return absl::InvalidArgumentError(absl::StrCat(
        "frames: expected ", per_frame, " values per frame (", bvh_.joints.size(), " joints, ", per_frame,
        " channels), got ", values, " values for ", count, count == 1 ? " frame" : " frames"));
  bvh_.motion.resize(count, per_frame);
  for (long i = 0; i < values; ++i) {
    const double v = frames.values(static_cast<int>(i));
    if (!std::isfinite(v)) {
      const long column = i % per_frame;
      long joint = 0;
      while (column >= bvh_.first_channel(static_cast<int>(joint) + 1)) ++joint;
      const Channel channel = bvh_.joints[joint].channels[column - bvh_.first_channel(static_cast<int>(joint))];
      return absl::InvalidArgumentError(absl::StrCat("frames: value ", i, " (frame ", i / per_frame, ", joint '",
                                                     bvh_.joints[joint].name, "' ", std::string(ChannelName(channel)), ") is ", v,
                                                     ": values must be finite"));
    }
    bvh_.motion(i / per_frame, i % per_frame) = v;
  }
  return ClipFromCheckedBvh(bvh_, skeleton_);
}

FrameEncoder::FrameEncoder(Skeleton skeleton, Bvh layout, double frame_rate)
    : clip_(RestClip(skeleton, 0, frame_rate)), layout_(std::move(layout)) {
  for (const BvhJoint& joint : layout_.joints) {
    bool positioned = false;
    for (Channel c : joint.channels) positioned |= !IsRotation(c);
    offset_only_.push_back(!positioned);
  }
}

absl::Status FrameEncoder::Encode(const std::vector<StreamFrame>& frames,
                                  google::protobuf::RepeatedPtrField<v1::OutputFrame>* out) {
  if (frames.empty()) return absl::OkStatus();
  const std::size_t J = static_cast<std::size_t>(clip_.num_joints());
  // Keep only the previous batch's last frame, then append this batch after it.
  const int keep = have_previous_ ? 1 : 0;
  if (keep) {
    const std::size_t last = (static_cast<std::size_t>(clip_.num_frames) - 1) * J;
    clip_.rotations.erase(clip_.rotations.begin(), clip_.rotations.begin() + last);
    clip_.translations.erase(clip_.translations.begin(), clip_.translations.begin() + last);
  }
  clip_.num_frames = keep;
  for (const StreamFrame& frame : frames) {
    if (frame.rotations.size() != J || frame.translations.size() != J)
      return absl::InternalError("stylised frame has the wrong joint count");
    clip_.rotations.insert(clip_.rotations.end(), frame.rotations.begin(), frame.rotations.end());
    const std::size_t first = clip_.translations.size();
    clip_.translations.insert(clip_.translations.end(), frame.translations.begin(), frame.translations.end());
    for (std::size_t j = 0; j < J; ++j)
      if (offset_only_[j]) clip_.translations[first + j] = clip_.skeleton.offsets[j];
    ++clip_.num_frames;
  }
  auto bvh = BvhFromClip(clip_, layout_);
  if (!bvh.ok()) return bvh.status();
  have_previous_ = true;
  const int per_frame = bvh->num_channels();
  for (std::size_t i = 0; i < frames.size(); ++i) {
    v1::OutputFrame* f = out->Add();
    f->set_index(next_index_++);
    f->set_source_time(frames[i].source_time);
    const double* row = bvh->motion.row(static_cast<Eigen::Index>(i) + keep).data();
    f->mutable_values()->Add(row, row + per_frame);
  }
  return absl::OkStatus();
}

}  // namespace motionstyle::server
