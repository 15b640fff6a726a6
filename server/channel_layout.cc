#include "channel_layout.h"

#include <cmath>
#include <utility>

#include "absl/strings/str_cat.h"

namespace motionstyle::server {
namespace {

constexpr Channel kAllChannels[] = {Channel::kXposition, Channel::kYposition, Channel::kZposition,
                                    Channel::kXrotation, Channel::kYrotation, Channel::kZrotation};

bool IsRotation(Channel c) { return c == Channel::kXrotation || c == Channel::kYrotation || c == Channel::kZrotation; }

absl::StatusOr<Channel> ParseChannel(const std::string& name, const std::string& joint) {
  for (Channel c : kAllChannels)
    if (ChannelName(c) == name) return c;
  return absl::InvalidArgumentError(
      absl::StrCat("joint '", joint, "': unknown channel '", name, "' (expected Xposition ... Zrotation)"));
}

// A joint's channels from the message: known names, each at most once, rotations none or all.
absl::StatusOr<std::vector<Channel>> ParseChannels(const v1::Joint& joint) {
  std::vector<Channel> channels;
  int rotations = 0;
  for (const std::string& name : joint.channels()) {
    auto channel = ParseChannel(name, joint.name());
    if (!channel.ok()) return channel.status();
    for (Channel seen : channels)
      if (seen == *channel)
        return absl::InvalidArgumentError(absl::StrCat("joint '", joint.name(), "': channel '", name, "' appears twice"));
    rotations += IsRotation(*channel);
    channels.push_back(*channel);
  }
  if (rotations != 0 && rotations != 3)
    return absl::InvalidArgumentError(absl::StrCat("joint '", joint.name(), "' has ", rotations,
                                                   " rotation channels: a joint rotates about all three axes or none"));
  return channels;
}

// Joints of the message that differ from the model's, as text ("" when they match).
std::string DescribeMismatch(const v1::Skeleton& skeleton, const FeatureLayout& model) {
  Skeleton named;
  for (const v1::Joint& joint : skeleton.joints()) {
    named.names.push_back(joint.name());
    named.parents.push_back(joint.parent());
  }
  return DescribeSkeletonMismatch(model, named);
}

}  // namespace

void LayoutToProto(const Bvh& layout, v1::Skeleton* out) {
  out->clear_joints();
  for (const BvhJoint& joint : layout.joints) {
    v1::Joint* j = out->add_joints();
    j->set_name(joint.name);
    j->set_parent(joint.parent);
    for (int axis = 0; axis < 3; ++axis) j->add_offset(joint.offset[axis]);
    for (Channel c : joint.channels) j->add_channels(std::string(ChannelName(c)));
  }
}

absl::StatusOr<Bvh> LayoutFromProto(const v1::Skeleton& skeleton, const FeatureLayout& model) {
  if (std::string mismatch = DescribeMismatch(skeleton, model); !mismatch.empty())
    return absl::InvalidArgumentError(absl::StrCat("input skeleton is not the model's: ", mismatch));
  Bvh bvh = DefaultChannelLayout(model);
  for (int j = 0; j < skeleton.joints_size(); ++j) {
    const v1::Joint& joint = skeleton.joints(j);
    auto channels = ParseChannels(joint);
    if (!channels.ok()) return channels.status();
    bvh.joints[j].channels = *std::move(channels);
    if (joint.offset_size() == 3) {
      bvh.joints[j].offset = Vec3(joint.offset(0), joint.offset(1), joint.offset(2));
    } else if (joint.offset_size() != 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("joint '", joint.name(), "': offset has ", joint.offset_size(), " values, expected 3 (or none)"));
    }
  }
  if (ChannelsPerFrame(bvh) == 0) return absl::InvalidArgumentError("input skeleton has no channels");
  return bvh;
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
