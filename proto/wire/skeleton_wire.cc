#include "skeleton_wire.h"

#include <string>

#include "absl/strings/str_cat.h"
#include "motionstyle/clip.h"

namespace motionstyle {
namespace {

constexpr Channel kAllChannels[] = {Channel::kXposition, Channel::kYposition, Channel::kZposition,
                                    Channel::kXrotation, Channel::kYrotation, Channel::kZrotation};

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

}  // namespace

v1::Skeleton SkeletonProtoFromBvh(const Bvh& bvh) {
  v1::Skeleton skeleton;
  for (const BvhJoint& joint : bvh.joints) {
    v1::Joint* out = skeleton.add_joints();
    out->set_name(joint.name);
    out->set_parent(joint.parent);
    for (int a = 0; a < 3; ++a) out->add_offset(joint.offset[a]);
    for (Channel channel : joint.channels) out->add_channels(std::string(ChannelName(channel)));
  }
  return skeleton;
}

absl::StatusOr<Bvh> BvhLayoutFromProto(const v1::Skeleton& skeleton, double frame_rate, const Bvh* default_offsets) {
  Bvh bvh;
  bvh.frame_time = 1 / frame_rate;
  int channels = 0;
  for (int j = 0; j < skeleton.joints_size(); ++j) {
    const v1::Joint& joint = skeleton.joints(j);
    BvhJoint& out = bvh.joints.emplace_back();
    out.name = joint.name();
    out.parent = joint.parent();
    auto parsed = ParseChannels(joint);
    if (!parsed.ok()) return parsed.status();
    out.channels = *std::move(parsed);
    channels += static_cast<int>(out.channels.size());
    if (joint.offset_size() == 3) {
      out.offset = Vec3(joint.offset(0), joint.offset(1), joint.offset(2));
    } else if (joint.offset_size() == 0 && default_offsets != nullptr && j < static_cast<int>(default_offsets->joints.size())) {
      out.offset = default_offsets->joints[j].offset;
    } else {
      return absl::InvalidArgumentError(absl::StrCat("joint '", joint.name(), "': offset has ", joint.offset_size(),
                                                      " values, expected 3", default_offsets != nullptr ? " (or none)" : ""));
    }
  }
  if (channels == 0) return absl::InvalidArgumentError("input skeleton has no channels");
  bvh.motion.setZero(1, channels);
  if (auto checked = ClipFromBvh(bvh); !checked.ok())
    return absl::InvalidArgumentError(absl::StrCat("input skeleton: ", checked.status().message()));
  bvh.motion.resize(0, channels);
  return bvh;
}

RigOptions RigOptionsFromProto(const v1::RigOptions& options) {
  RigOptions out;
  for (const auto& [role, joint] : options.roles()) out.map[role] = joint;
  if (!options.units().empty()) out.units = options.units();
  if (!options.up().empty()) out.up = options.up();
  return out;
}

v1::RigOptions RigOptionsToProto(const RigOptions& options) {
  v1::RigOptions out;
  for (const auto& [role, joint] : options.map) (*out.mutable_roles())[role] = joint;
  if (options.units != "auto") out.set_units(options.units);
  if (options.up != "auto") out.set_up(options.up);
  return out;
}

absl::StatusOr<Stance> StanceFromProto(int stance) {
  switch (stance) {
    case v1::STANCE_ANY: return Stance::kAny;
    case v1::STANCE_STEPPING: return Stance::kStepping;
    case v1::STANCE_STANDING: return Stance::kStanding;
    default: break;
  }
  return absl::InvalidArgumentError(absl::StrCat("stance ", stance, " is not STANCE_ANY (0), STANCE_STEPPING (1) or STANCE_STANDING (2)"));
}

v1::Stance StanceToProto(Stance stance) {
  switch (stance) {
    case Stance::kStepping: return v1::STANCE_STEPPING;
    case Stance::kStanding: return v1::STANCE_STANDING;
    case Stance::kAny: break;
  }
  return v1::STANCE_ANY;
}

absl::StatusOr<FrameFormat> FrameFormatFromProto(int format) {
  switch (format) {
    case v1::FRAME_FORMAT_CHANNELS: return FrameFormat::kChannels;
    case v1::FRAME_FORMAT_QUATERNIONS: return FrameFormat::kQuaternions;
    default: break;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("frame_format ", format, " is not FRAME_FORMAT_CHANNELS (0) or FRAME_FORMAT_QUATERNIONS (1)"));
}

v1::FrameFormat FrameFormatToProto(FrameFormat format) {
  return format == FrameFormat::kQuaternions ? v1::FRAME_FORMAT_QUATERNIONS : v1::FRAME_FORMAT_CHANNELS;
}

}  // namespace motionstyle
