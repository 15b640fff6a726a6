// Body-part masks: how much of a style each joint of the model's skeleton takes.
//
// Parts are named on the humanoid roles (rig.h), so a mask means the same on any rig mapped
// onto the model (model_rig.h); a joint with no role of its own belongs to its nearest
// ancestor's. The parts:
//   whole-body, lower-body (pelvis and legs), upper-body (spine and everything above it),
//   legs, left-leg, right-leg (thigh to toe), arms, left-arm, right-arm (clavicle to hand),
//   spine-and-head (spine, chest, neck, head).
// A spec is a comma-separated union of parts and joint names of the model's skeleton
// ("legs,Spine"). The edge is soft: a joint of the mask with a neighbour (its parent or a
// child) outside it takes half the style, so the seam does not crack; a mask and its
// complement (lower-body and upper-body) add up to the whole body but for those two halves.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "motionstyle/model.h"
#include "motionstyle/rig.h"

namespace motionstyle {

struct BodyMask {
  std::string spec;                  // as given; "" or "whole-body": every joint fully
  std::vector<float> joint_weight;   // per joint of the model's skeleton, in [0, 1]; empty: 1
  // The legs' mean weight: how much of the gait the style carries. The output's timing, root
  // height and stride follow the styles in proportion to it, and the source's own timing
  // where no style has the legs (an upper-body style keeps the source's steps).
  float legs = 1;

  bool whole_body() const;
  float at(int joint) const { return joint_weight.empty() ? 1.0f : joint_weight[joint]; }
};

// The part names above, in that order.
std::vector<std::string> BodyPartNames();

// The mask of `spec` on the model's skeleton. INVALID_ARGUMENT naming the unknown name and
// listing the parts ("unknown body part 'torso': expected whole-body, lower-body, ... or a
// joint of the model's skeleton").
absl::StatusOr<BodyMask> MakeBodyMask(const Model& model, std::string_view spec);

// The same on any skeleton with its humanoid roles (a user's rig: what the viewer shows),
// joint names being that skeleton's.
absl::StatusOr<BodyMask> MakeBodyMask(const Skeleton& skeleton, const Rig& rig, std::string_view spec);

}  // namespace motionstyle
