// Which joints of a skeleton play which humanoid role, and the file's units and up axis.
//
// A rig is what retargeting (retarget.h) needs to know about a skeleton it has never seen:
// the pelvis, the spine, the neck and head, and per side the clavicle, upper arm, forearm,
// hand, thigh, shin, foot and toe. Roles are found, in this order:
//   1. an explicit map (role name -> joint name), when the user gives one (ReadRigMap);
//      roles it leaves out are filled from the naming conventions;
//   2. the built-in naming conventions, any namespace prefix ("mixamorig:", "Beta:",
//      "Character1_", "Bip01 ") stripped: the bundled (Bandai) rig, CMU / Mixamo /
//      MotionBuilder HumanIK, Xsens MVN / 100STYLE / MocapBank, classic Biovision, Unreal,
//      Unity, Rigify, MakeHuman, Second Life / DAZ and SMPL; the convention that maps the most
//      roles wins;
//   3. otherwise the structure: two leg chains and a spine from the pelvis, two arm chains
//      and a neck from the upper spine, sides from the direction the feet point. A
//      structural match must also stand like a person (legs below the pelvis, the chest
//      above it) in the rest pose or some frame, so a quadruped or a snake is not mapped by force.
// The trunk joints follow from the limbs: the chest is where the arms and the neck branch,
// the pelvis where the legs and the spine do, the spine the first joint above the pelvis.
// Joints between two mapped joints (CMU's LHipJoint, Mixamo's Spine1, Neck1) are not
// mapped: retargeting folds them into their neighbours.
#pragma once

#include <array>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "motionstyle/clip.h"

namespace motionstyle {

enum class Role {
  kPelvis, kSpine, kChest, kNeck, kHead,
  kLeftClavicle, kLeftUpperArm, kLeftForearm, kLeftHand, kLeftThigh, kLeftShin, kLeftFoot, kLeftToe,
  kRightClavicle, kRightUpperArm, kRightForearm, kRightHand, kRightThigh, kRightShin, kRightFoot, kRightToe,
};
inline constexpr int kNumRoles = 21;

// "pelvis", "spine", "chest", "neck", "head", "left_clavicle", "left_upper_arm",
// "left_forearm", "left_hand", "left_thigh", "left_shin", "left_foot", "left_toe", "right_...":
// the names map files and messages use.
std::string_view RoleName(Role role);

// The names of the built-in naming conventions, in the order they are tried.
std::vector<std::string> RigConventionNames();

// A rig cannot do without these: the pelvis, the spine, both thighs, shins, feet, upper arms
// and forearms, and the neck or the head. The chest, clavicles, hands and toes are optional
// (retargeting gives a missing one its reference pose).
bool RoleRequired(Role role);

struct Rig {
  std::array<int, kNumRoles> joints;  // joint index per role, -1 where the rig has none
  // How the roles were found: a convention's name ("cmu/mixamo/humanik", "bandai", ...),
  // "map" (with the convention that filled the rest, "map+xsens"), or "structural".
  std::string convention;
  std::string units;                  // "cm", "m", "mm", "dm", "in", or "custom"
  double cm_per_unit = 1;
  bool units_detected = true;         // false: given by the caller
  std::string up;                     // "+y", "+z", "-y", ...: the file's up axis
  Vec3 up_axis = Vec3::UnitY();       // the same as a unit vector in file coordinates
  bool up_detected = true;
  double leg_length = 0;              // hip to ankle in file units, mean of both legs

  int joint(Role role) const { return joints[static_cast<int>(role)]; }
};

struct RigOptions {
  std::map<std::string, std::string> map;  // role name -> joint name (ReadRigMap)
  std::string units = "auto";              // "auto", "cm", "m", "mm", "dm", "in"
  std::string up = "auto";                 // "auto", "y", "z", "x", "-y", "-z", "-x" (also "+y"...)
};

// Role -> joint name map from a JSON file: {"pelvis": "Hips", "left_thigh": "LeftUpLeg", ...}.
// Errors name the file and the key (unknown role, a value that is not a string).
absl::StatusOr<std::map<std::string, std::string>> ReadRigMap(const std::string& path);

// The rig of `clip`'s skeleton (its frames decide the up axis and, for a structural match,
// that it stands like a person). INVALID_ARGUMENT when it is not a humanoid, naming the
// required roles that could not be found ("not a humanoid skeleton: no joint for left_thigh,
// right_thigh (tried the naming conventions and the structure)"), or for a bad option (a map
// naming a joint the skeleton does not have, an unknown role, units or up axis).
absl::StatusOr<Rig> FindRig(const Clip& clip, const RigOptions& options = {});

// A table for people: one line per role with the joint, then the convention, units, up axis,
// leg length and the joints no role names.
std::string DescribeRig(const Skeleton& skeleton, const Rig& rig);

}  // namespace motionstyle
