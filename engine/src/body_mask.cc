#include "motionstyle/body_mask.h"

#include <algorithm>
#include <set>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/ascii.h"
#include "absl/strings/str_split.h"
#include "motionstyle/model_rig.h"
#include "motionstyle/rig.h"

namespace motionstyle {
namespace {

using R = Role;

const std::vector<R>& LeftLeg() {
  static const std::vector<R>& roles = *new std::vector<R>{R::kLeftThigh, R::kLeftShin, R::kLeftFoot, R::kLeftToe};
  return roles;
}
const std::vector<R>& RightLeg() {
  static const std::vector<R>& roles = *new std::vector<R>{R::kRightThigh, R::kRightShin, R::kRightFoot, R::kRightToe};
  return roles;
}
const std::vector<R>& LeftArm() {
  static const std::vector<R>& roles = *new std::vector<R>{R::kLeftClavicle, R::kLeftUpperArm, R::kLeftForearm, R::kLeftHand};
  return roles;
}
const std::vector<R>& RightArm() {
  static const std::vector<R>& roles = *new std::vector<R>{R::kRightClavicle, R::kRightUpperArm, R::kRightForearm, R::kRightHand};
  return roles;
}
const std::vector<R>& SpineAndHead() {
  static const std::vector<R>& roles = *new std::vector<R>{R::kSpine, R::kChest, R::kNeck, R::kHead};
  return roles;
}

// The roles of a part; false for a name that is not one.
bool PartRoles(std::string_view part, std::set<R>* roles) {
  auto add = [&](const std::vector<R>& r) { roles->insert(r.begin(), r.end()); };
  if (part == "whole-body") {
    for (int r = 0; r < kNumRoles; ++r) roles->insert(static_cast<R>(r));
  } else if (part == "lower-body") {
    roles->insert(R::kPelvis);
    add(LeftLeg());
    add(RightLeg());
  } else if (part == "upper-body") {
    add(SpineAndHead());
    add(LeftArm());
    add(RightArm());
  } else if (part == "legs") {
    add(LeftLeg());
    add(RightLeg());
  } else if (part == "left-leg") {
    add(LeftLeg());
  } else if (part == "right-leg") {
    add(RightLeg());
  } else if (part == "arms") {
    add(LeftArm());
    add(RightArm());
  } else if (part == "left-arm") {
    add(LeftArm());
  } else if (part == "right-arm") {
    add(RightArm());
  } else if (part == "spine-and-head") {
    add(SpineAndHead());
  } else {
    return false;
  }
  return true;
}

}  // namespace

bool BodyMask::whole_body() const {
  return std::all_of(joint_weight.begin(), joint_weight.end(), [](float w) { return w == 1.0f; });
}

std::vector<std::string> BodyPartNames() {
  return {"whole-body", "lower-body", "upper-body", "legs", "left-leg", "right-leg",
          "arms", "left-arm", "right-arm", "spine-and-head"};
}

absl::StatusOr<BodyMask> MakeBodyMask(const Model& model, std::string_view spec) {
  if (spec.empty() || spec == "whole-body") return MakeBodyMask(model.layout.skeleton, Rig(), spec);
  auto rig = ModelRig(model);
  if (!rig.ok()) return rig.status();
  return MakeBodyMask(model.layout.skeleton, *rig, spec);
}

absl::StatusOr<BodyMask> MakeBodyMask(const Skeleton& skeleton, const Rig& rig, std::string_view spec) {
  BodyMask mask;
  mask.spec = std::string(spec);
  if (spec.empty() || spec == "whole-body") return mask;
  const int J = skeleton.num_joints();
  // Each joint's role: its own, else its nearest ancestor's (the root's: the pelvis).
  std::vector<int> role(J, static_cast<int>(R::kPelvis));
  for (int j = 0; j < J; ++j) {
    if (skeleton.parents[j] >= 0) role[j] = role[skeleton.parents[j]];
    for (int r = 0; r < kNumRoles; ++r)
      if (rig.joints[r] == j) role[j] = r;
  }
  std::vector<bool> in(J, false);
  for (absl::string_view piece : absl::StrSplit(absl::string_view(spec.data(), spec.size()), ',', absl::SkipWhitespace())) {
    const std::string name(absl::StripAsciiWhitespace(piece));
    std::set<R> roles;
    if (PartRoles(name, &roles)) {
      for (int j = 0; j < J; ++j)
        if (roles.count(static_cast<R>(role[j]))) in[j] = true;
      continue;
    }
    const auto joint = std::find(skeleton.names.begin(), skeleton.names.end(), name);
    if (joint == skeleton.names.end())
      return absl::InvalidArgumentError(absl::StrCat("unknown body part '", name, "': expected ",
                                                     absl::StrJoin(BodyPartNames(), ", "),
                                                     " or a joint of the model's skeleton (",
                                                     absl::StrJoin(skeleton.names, ", "), ")"));
    in[joint - skeleton.names.begin()] = true;
  }
  // The soft edge: half weight where a joint of the mask meets one outside it.
  mask.joint_weight.assign(J, 0.0f);
  for (int j = 0; j < J; ++j) {
    if (!in[j]) continue;
    bool edge = skeleton.parents[j] >= 0 && !in[skeleton.parents[j]];
    for (int c = 0; c < J; ++c)
      if (skeleton.parents[c] == j && !in[c]) edge = true;
    mask.joint_weight[j] = edge ? 0.5f : 1.0f;
  }
  std::set<R> legs;
  PartRoles("legs", &legs);
  double sum = 0;
  int count = 0;
  for (int j = 0; j < J; ++j)
    if (legs.count(static_cast<R>(role[j]))) sum += mask.joint_weight[j], ++count;
  mask.legs = count ? static_cast<float>(sum / count) : 1.0f;
  return mask;
}

}  // namespace motionstyle
