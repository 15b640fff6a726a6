#include "motionstyle/rig.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "motionstyle/feature_layout.h"
#include "motionstyle/read_file.h"

namespace motionstyle {
namespace {

constexpr std::array<const char*, kNumRoles> kRoleNames = {
    "pelvis",         "spine",          "chest",        "neck",       "head",
    "left_clavicle",  "left_upper_arm", "left_forearm", "left_hand",  "left_thigh",
    "left_shin",      "left_foot",      "left_toe",     "right_clavicle", "right_upper_arm",
    "right_forearm",  "right_hand",     "right_thigh",  "right_shin", "right_foot",
    "right_toe"};

// The eight limb roles of one side, in the order of Role.
enum Limb { kClavicle, kUpperArm, kForearm, kHand, kThigh, kShin, kFoot, kToe, kNumLimbs };

Role LimbRole(int side, int limb) {
  return static_cast<Role>((side == 1 ? static_cast<int>(Role::kLeftClavicle) : static_cast<int>(Role::kRightClavicle)) +
                           limb);
}

// A naming convention: the side-less, lower-case, separator-free names of each limb joint.
struct Convention {
  const char* name;
  std::array<std::vector<std::string_view>, kNumLimbs> limbs;
};

// Never destroyed (as every table here that threads read): a server's threads may still map
// a stream's rig while the process exits, after the static destructors ran (the request
// fuzzer found a read of this table freed at exit).
const std::vector<Convention>& Conventions() {
  static const std::vector<Convention>& conventions = *new std::vector<Convention>{
      {"bandai", {{{"shoulder"}, {"upperarm"}, {"lowerarm"}, {"hand"}, {"upperleg"}, {"lowerleg"}, {"foot"}, {"toes"}}}},
      {"cmu/mixamo/humanik",
       {{{"shoulder"}, {"arm"}, {"forearm"}, {"hand"}, {"upleg"}, {"leg"}, {"foot"}, {"toebase", "toe"}}}},
      {"xsens/mocapbank",
       {{{"collar"}, {"shoulder"}, {"elbow"}, {"wrist"}, {"hip"}, {"knee"}, {"ankle"}, {"toe", "toes"}}}},
      {"biovision",
       {{{"collar"}, {"uparm", "upperarm"}, {"lowarm", "lowerarm"}, {"hand"}, {"upleg"}, {"lowleg"}, {"foot"}, {"toe"}}}},
      {"unreal", {{{"clavicle"}, {"upperarm"}, {"lowerarm"}, {"hand"}, {"thigh"}, {"calf"}, {"foot"}, {"ball"}}}},
      {"unity", {{{"shoulder"}, {"upperarm"}, {"lowerarm"}, {"hand"}, {"upperleg"}, {"lowerleg"}, {"foot"}, {"toes"}}}},
      {"rigify", {{{"shoulder"}, {"upperarm"}, {"forearm"}, {"hand"}, {"thigh"}, {"shin"}, {"foot"}, {"toe"}}}},
      {"makehuman", {{{"clavicle"}, {"uparm"}, {"loarm"}, {"hand"}, {"upleg"}, {"loleg"}, {"foot"}, {"toe"}}}},
      {"secondlife/daz",
       {{{"collar", "mcollar"}, {"shldr", "mshoulder"}, {"forearm", "melbow"}, {"hand", "mwrist"}, {"thigh", "mhip"},
         {"shin", "mknee"}, {"foot", "mankle"}, {"toe", "mtoe"}}}},
      {"smpl", {{{"collar"}, {"shoulder"}, {"elbow"}, {"wrist"}, {"hip"}, {"knee"}, {"ankle"}, {"foot"}}}},
  };
  return conventions;
}

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

bool StartsWith(std::string_view s, std::string_view p) { return s.substr(0, p.size()) == p; }
bool EndsWith(std::string_view s, std::string_view p) {
  return s.size() >= p.size() && s.substr(s.size() - p.size()) == p;
}

// A joint name without namespace and side: side 1 left, 2 right, 0 none; base lower-case
// with separators removed ("mixamorig:LeftUpLeg" -> 1, "upleg"; "thigh.R" -> 2, "thigh").
struct NameParts {
  int side = 0;
  std::string base;
};

NameParts SplitName(std::string_view name) {
  if (auto colon = name.rfind(':'); colon != std::string_view::npos) name.remove_prefix(colon + 1);
  std::string lower = Lower(name);
  // Rig-wide prefixes: "Character1_", "Bip01 ", "Bip001 ", "DEF-".
  for (std::string_view p : {"character", "bip0", "bip"}) {
    if (!StartsWith(lower, p)) continue;
    std::size_t i = p.size();
    while (i < lower.size() && std::isdigit(static_cast<unsigned char>(lower[i]))) ++i;
    if (i < lower.size() && (lower[i] == '_' || lower[i] == ' ') && (i > p.size() || p == "bip0")) {
      name.remove_prefix(i + 1);
      lower.erase(0, i + 1);
    }
  }
  if (StartsWith(lower, "def-")) name.remove_prefix(4), lower.erase(0, 4);
  NameParts parts;
  std::string rest(name);
  auto strip = [&](std::size_t from, std::size_t count, int side) {
    parts.side = side;
    rest.erase(from, count);
  };
  const auto is_sep = [](char c) { return c == '_' || c == '.' || c == ' ' || c == '-'; };
  if (StartsWith(lower, "left")) strip(0, 4, 1);
  else if (StartsWith(lower, "right")) strip(0, 5, 2);
  else if (EndsWith(lower, "left")) strip(lower.size() - 4, 4, 1);
  else if (EndsWith(lower, "right")) strip(lower.size() - 5, 5, 2);
  else if (lower.size() > 2 && is_sep(lower[lower.size() - 2]) && (lower.back() == 'l' || lower.back() == 'r'))
    strip(lower.size() - 2, 2, lower.back() == 'l' ? 1 : 2);
  else if (lower.size() > 2 && is_sep(lower[1]) && (lower[0] == 'l' || lower[0] == 'r'))
    strip(0, 2, lower[0] == 'l' ? 1 : 2);
  else if (rest.size() > 1 && (rest[0] == 'L' || rest[0] == 'R' || rest[0] == 'l' || rest[0] == 'r') &&
           std::isupper(static_cast<unsigned char>(rest[1])))
    strip(0, 1, (rest[0] == 'L' || rest[0] == 'l') ? 1 : 2);
  else if (std::size_t at = lower.find("left"); at != std::string::npos) strip(at, 4, 1);
  else if (std::size_t at2 = lower.find("right"); at2 != std::string::npos) strip(at2, 5, 2);
  for (char c : rest)
    if (std::isalnum(static_cast<unsigned char>(c))) parts.base += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return parts;
}

bool IsAncestor(const Skeleton& s, int ancestor, int j) {
  for (int k = j; k >= 0; k = s.parents[k])
    if (k == ancestor) return true;
  return false;
}

int Depth(const Skeleton& s, int j) {
  int d = 0;
  for (int k = s.parents[j]; k >= 0; k = s.parents[k]) ++d;
  return d;
}

int CommonAncestor(const Skeleton& s, const std::vector<int>& joints) {
  int a = -1;
  for (int j : joints) {
    if (j < 0) continue;
    if (a < 0) { a = j; continue; }
    while (!IsAncestor(s, a, j)) a = s.parents[a];
  }
  return a;
}

// The joints strictly between `ancestor` and `j` (from the top), or empty.
std::vector<int> PathBetween(const Skeleton& s, int ancestor, int j) {
  std::vector<int> path;
  for (int k = s.parents[j]; k >= 0 && k != ancestor; k = s.parents[k]) path.push_back(k);
  std::reverse(path.begin(), path.end());
  return path;
}

using Roles = std::array<int, kNumRoles>;
Roles NoRoles() {
  Roles r;
  r.fill(-1);
  return r;
}
int& At(Roles& r, Role role) { return r[static_cast<int>(role)]; }
int At(const Roles& r, Role role) { return r[static_cast<int>(role)]; }

// Drops limb roles whose joint is not below the previous limb joint of the same chain.
void KeepChainsConsistent(const Skeleton& s, Roles& roles) {
  for (int side : {1, 2}) {
    for (auto chain : {std::array<int, 4>{kClavicle, kUpperArm, kForearm, kHand},
                       std::array<int, 4>{kThigh, kShin, kFoot, kToe}}) {
      int previous = -1;
      for (int limb : chain) {
        int& j = At(roles, LimbRole(side, limb));
        if (j < 0) continue;
        if (previous >= 0 && (j == previous || !IsAncestor(s, previous, j))) j = -1;
        else previous = j;
      }
    }
    // An arm chain below a leg or the other way round is no chain.
    int ua = At(roles, LimbRole(side, kUpperArm)), th = At(roles, LimbRole(side, kThigh));
    if (ua >= 0 && th >= 0 && (IsAncestor(s, ua, th) || IsAncestor(s, th, ua))) At(roles, LimbRole(side, kUpperArm)) = -1;
  }
}

// The neck and head by name ("neck*", "head"; the shallowest of each), -1 where none.
struct NamedTop {
  int neck = -1, head = -1;
};
NamedTop FindNamedTop(const Skeleton& s, const std::vector<NameParts>& names) {
  NamedTop top;
  for (int j = 0; j < s.num_joints(); ++j) {
    const NameParts& p = names[j];
    if (p.side != 0) continue;
    if ((p.base == "head" || p.base == "mhead") && (top.head < 0 || Depth(s, j) < Depth(s, top.head))) top.head = j;
    if ((StartsWith(p.base, "neck") || p.base == "mneck") && (top.neck < 0 || Depth(s, j) < Depth(s, top.neck)))
      top.neck = j;
  }
  return top;
}

// Fills the neck and head from `named` where the roles have none, then the trunk from the limbs.
void FillTrunk(const Skeleton& s, const NamedTop& named, Roles& roles) {
  if (At(roles, Role::kHead) < 0) At(roles, Role::kHead) = named.head;
  if (At(roles, Role::kNeck) < 0) At(roles, Role::kNeck) = named.neck;
  int& neck = At(roles, Role::kNeck);
  int& head = At(roles, Role::kHead);
  if (neck >= 0 && head >= 0 && !IsAncestor(s, neck, head)) neck = -1;
  const int top = neck >= 0 ? neck : head;
  int& chest = At(roles, Role::kChest);
  int& spine = At(roles, Role::kSpine);
  int& pelvis = At(roles, Role::kPelvis);
  const auto arm = [&](int side) {
    const int c = At(roles, LimbRole(side, kClavicle));
    return c >= 0 ? c : At(roles, LimbRole(side, kUpperArm));
  };
  if (chest < 0 && top >= 0 && arm(1) >= 0 && arm(2) >= 0) {
    chest = CommonAncestor(s, {arm(1), arm(2), top});
    if (chest == top) chest = -1;
  }
  if (pelvis < 0) {
    const int l = At(roles, Role::kLeftThigh), r = At(roles, Role::kRightThigh);
    if (l >= 0 && r >= 0) pelvis = CommonAncestor(s, {l, r, chest >= 0 ? chest : top});
  }
  if (pelvis >= 0 && chest == pelvis) chest = -1;
  if (spine < 0 && pelvis >= 0) {
    const int upper = chest >= 0 ? chest : top;
    if (upper >= 0 && upper != pelvis && IsAncestor(s, pelvis, upper)) {
      std::vector<int> path = PathBetween(s, pelvis, upper);
      // The chest with nothing between it and the pelvis is the spine.
      if (path.empty() && chest >= 0) {
        spine = chest;
        chest = -1;
      } else if (!path.empty()) {
        spine = path.front();
      }
    }
  }
}

int CountRoles(const Roles& r) {
  return static_cast<int>(std::count_if(r.begin(), r.end(), [](int j) { return j >= 0; }));
}

std::vector<Role> MissingRequired(const Roles& roles) {
  std::vector<Role> missing;
  for (int i = 0; i < kNumRoles; ++i) {
    const Role role = static_cast<Role>(i);
    if (role == Role::kNeck || role == Role::kHead) continue;
    if (RoleRequired(role) && roles[i] < 0) missing.push_back(role);
  }
  if (At(roles, Role::kNeck) < 0 && At(roles, Role::kHead) < 0) missing.push_back(Role::kHead);
  return missing;
}

Roles ByConvention(const Skeleton& s, const std::vector<NameParts>& names, const Convention& c) {
  Roles roles = NoRoles();
  for (int j = 0; j < s.num_joints(); ++j) {
    const NameParts& p = names[j];
    if (p.side == 0) continue;
    for (int limb = 0; limb < kNumLimbs; ++limb)
      for (std::string_view name : c.limbs[limb])
        if (p.base == name) {
          // Prefer the shallowest joint, a helper's "__" name (MakeHuman's offset joints) last.
          int& slot = At(roles, LimbRole(p.side, limb));
          const auto rank = [&](int k) { return std::make_pair(s.names[k][0] == '_', Depth(s, k)); };
          if (slot < 0 || rank(j) < rank(slot)) slot = j;
        }
  }
  return roles;
}

// World positions of one pose (rest when `clip` is null).
std::vector<Vec3> PosePositions(const Skeleton& s, const Clip* clip, int frame) {
  const int n = s.num_joints();
  std::vector<Quat> local(n, Quat::Identity()), world(n);
  std::vector<Vec3> translation(s.offsets), positions(n);
  if (clip != nullptr)
    for (int j = 0; j < n; ++j) local[j] = clip->rotation(frame, j), translation[j] = clip->translation(frame, j);
  ForwardKinematics(s, local.data(), translation.data(), world.data(), positions.data());
  return positions;
}

// A subtree's chain: from `j` down the child with the deepest subtree, to a leaf.
std::vector<int> Chain(const Skeleton& s, int j) {
  std::vector<int> chain = {j};
  std::vector<int> height(s.num_joints(), 0);
  for (int k = s.num_joints() - 1; k > 0; --k) height[s.parents[k]] = std::max(height[s.parents[k]], height[k] + 1);
  for (;;) {
    const std::vector<int> children = s.Children(chain.back());
    if (children.empty()) break;
    chain.push_back(*std::max_element(children.begin(), children.end(),
                                      [&](int a, int b) { return height[a] < height[b]; }));
  }
  return chain;
}

int SubtreeSize(const Skeleton& s, int j) {
  int n = 0;
  for (int k = j; k < s.num_joints(); ++k)
    if (IsAncestor(s, j, k)) ++n;
  return n;
}

// Assigns a limb chain's roles: the two longest consecutive bones are upper limb and lower
// limb, the joint after them the hand or foot, one after that the toe, one before the clavicle.
void AssignLimb(const std::vector<int>& chain, const std::vector<Vec3>& rest, bool leg, int side, Roles& roles) {
  if (chain.size() < 3) return;
  std::size_t best = 0;
  double best_length = -1;
  for (std::size_t i = 0; i + 2 < chain.size(); ++i) {
    const double length = (rest[chain[i + 1]] - rest[chain[i]]).norm() + (rest[chain[i + 2]] - rest[chain[i + 1]]).norm();
    if (length > best_length) best_length = length, best = i;
  }
  const int first = leg ? kThigh : kUpperArm;
  At(roles, LimbRole(side, first)) = chain[best];
  At(roles, LimbRole(side, first + 1)) = chain[best + 1];
  At(roles, LimbRole(side, first + 2)) = chain[best + 2];
  if (leg && best + 3 < chain.size()) At(roles, LimbRole(side, kToe)) = chain[best + 3];
  if (!leg && best > 0) At(roles, LimbRole(side, kClavicle)) = chain[best - 1];
}

// Two leg chains and a spine from the pelvis, two arm chains and a neck from the chest.
Roles Structural(const Skeleton& s, const Clip& clip) {
  Roles roles = NoRoles();
  const int pelvis = FindTrajectoryJoint(s);
  std::vector<int> branches = s.Children(pelvis);
  if (branches.size() < 3) return roles;
  std::sort(branches.begin(), branches.end(), [&](int a, int b) { return SubtreeSize(s, a) > SubtreeSize(s, b); });
  const std::vector<Vec3> rest = PosePositions(s, nullptr, 0);
  // The spine carries the most joints (arms and head); the legs are the next two.
  const int spine_branch = branches[0];
  int chest = -1;
  for (int j = spine_branch; j >= 0;) {
    const std::vector<int> children = s.Children(j);
    if (children.size() >= 3) { chest = j; break; }
    if (children.empty()) break;
    j = *std::max_element(children.begin(), children.end(),
                          [&](int a, int b) { return SubtreeSize(s, a) < SubtreeSize(s, b); });
  }
  if (chest < 0) return roles;
  std::vector<int> up_branches = s.Children(chest);
  // The neck is the branch whose chain goes furthest from the pelvis along the spine.
  const Vec3 spine_dir = (rest[chest] - rest[pelvis]).normalized();
  std::sort(up_branches.begin(), up_branches.end(), [&](int a, int b) {
    return (rest[Chain(s, a).back()] - rest[chest]).dot(spine_dir) > (rest[Chain(s, b).back()] - rest[chest]).dot(spine_dir);
  });
  if (up_branches.size() < 3) return roles;  // a neck and two arms
  std::vector<int> neck_chain = Chain(s, up_branches[0]);
  At(roles, Role::kPelvis) = pelvis;
  At(roles, Role::kChest) = chest;
  At(roles, Role::kNeck) = neck_chain[0];
  if (neck_chain.size() > 1) At(roles, Role::kHead) = neck_chain[1];
  const std::vector<int> legs[2] = {Chain(s, branches[1]), Chain(s, branches[2])};
  const std::vector<int> arms[2] = {Chain(s, up_branches[1]), Chain(s, up_branches[2])};
  // A leg is hip, knee and ankle at least (the request fuzzer found a one-joint "leg" read
  // past its end below); without two, the legs' roles stay unknown and FindRig says so.
  if (legs[0].size() < 3 || legs[1].size() < 3) return roles;
  // Sides: left x up = forward, with forward the way the feet (or toes) point in frame 0.
  const std::vector<Vec3> pose = PosePositions(s, &clip, 0);
  const Vec3 up = (pose[chest] - pose[pelvis]).normalized();
  const Vec3 lateral = pose[legs[0][0]] - pose[legs[1][0]];
  // Where the feet point (toe joints or End Sites) and the knees bend, over the frames.
  Vec3 toe_dir = Vec3::Zero();
  const int n = s.num_joints();
  std::vector<Quat> world(n);
  std::vector<Vec3> positions(n);
  for (int f = 0; f < clip.num_frames; f += std::max(1, clip.num_frames / 16)) {
    ForwardKinematics(s, &clip.rotations[static_cast<std::size_t>(f) * n], &clip.translations[static_cast<std::size_t>(f) * n],
                      world.data(), positions.data());
    for (const std::vector<int>& leg : legs) {
      const int end = leg.back();
      if (s.has_end_site[end]) toe_dir += world[end] * s.end_sites[end];
      if (leg.size() >= 4) toe_dir += positions[end] - positions[leg[leg.size() - 2]];
      const Vec3 hip = positions[leg[0]], ankle = positions[leg[std::min<std::size_t>(2, leg.size() - 1)]];
      toe_dir += positions[leg[1]] - 0.5 * (hip + ankle);
    }
  }
  // Names say the side when they can ("_L", "Left..."); else the feet point forward.
  const auto named_side = [&](const std::vector<int>& chain) {
    for (int j : chain)
      if (int side = SplitName(s.names[j]).side; side != 0) return side;
    return 0;
  };
  const int named = named_side(legs[0]);
  const bool first_is_left = named != 0 ? named == 1 : lateral.cross(up).dot(toe_dir) >= 0;
  const int leg_side[2] = {first_is_left ? 1 : 2, first_is_left ? 2 : 1};
  for (int i = 0; i < 2; ++i) AssignLimb(legs[i], rest, true, leg_side[i], roles);
  const Vec3 left = first_is_left ? lateral : Vec3(-lateral);
  const int arm_named = named_side(arms[0]);
  const bool arm0_left = arm_named != 0 ? arm_named == 1 : (pose[arms[0].back()] - pose[arms[1].back()]).dot(left) >= 0;
  AssignLimb(arms[0], rest, false, arm0_left ? 1 : 2, roles);
  AssignLimb(arms[1], rest, false, arm0_left ? 2 : 1, roles);
  const std::vector<int> path = PathBetween(s, pelvis, chest);
  At(roles, Role::kSpine) = path.empty() ? chest : path.front();
  if (path.empty()) At(roles, Role::kChest) = -1;
  return roles;
}

// The file's up axis: the direction from the feet to the head, over the clip's frames.
Vec3 DetectUp(const Skeleton& s, const Clip& clip, const Roles& roles) {
  const int top = At(roles, Role::kHead) >= 0 ? At(roles, Role::kHead) : At(roles, Role::kNeck);
  Vec3 sum = Vec3::Zero();
  const int step = std::max(1, clip.num_frames / 32);
  const std::vector<int> joints = WithAncestors(s, {top, At(roles, Role::kLeftFoot), At(roles, Role::kRightFoot)});
  std::vector<Quat> world(s.num_joints());
  std::vector<Vec3> p(s.num_joints());
  for (int f = 0; f < clip.num_frames; f += step) {
    FramePositions(clip, f, joints, world.data(), p.data());
    sum += (p[top] - 0.5 * (p[At(roles, Role::kLeftFoot)] + p[At(roles, Role::kRightFoot)])).normalized();
  }
  int axis = 0;
  sum.cwiseAbs().maxCoeff(&axis);
  Vec3 up = Vec3::Zero();
  up[axis] = sum[axis] >= 0 ? 1 : -1;
  return up;
}

std::string AxisName(const Vec3& up) {
  int axis = 0;
  up.cwiseAbs().maxCoeff(&axis);
  return std::string(up[axis] >= 0 ? "+" : "-") + "xyz"[axis];
}

// Stands like a person in the rest pose or in some frame: feet well below the pelvis, the
// neck or head above it, along `up`.
bool StandsUpright(const Skeleton& s, const Clip& clip, const Roles& roles, const Vec3& up, double leg) {
  const int chest = At(roles, Role::kChest) >= 0 ? At(roles, Role::kChest) : At(roles, Role::kSpine);
  const auto upright = [&](const std::vector<Vec3>& p) {
    const Vec3 pelvis = p[At(roles, Role::kPelvis)];
    const double feet = std::min((pelvis - p[At(roles, Role::kLeftFoot)]).dot(up), (pelvis - p[At(roles, Role::kRightFoot)]).dot(up));
    return feet > 0.5 * leg && (p[chest] - pelvis).dot(up) > 0.3 * leg;
  };
  if (upright(PosePositions(s, nullptr, 0))) return true;
  const int step = std::max(1, clip.num_frames / 32);
  const std::vector<int> joints = WithAncestors(
      s, {At(roles, Role::kPelvis), At(roles, Role::kLeftFoot), At(roles, Role::kRightFoot), chest});
  std::vector<Quat> world(s.num_joints());
  std::vector<Vec3> p(s.num_joints());
  for (int f = 0; f < clip.num_frames; f += step) {
    FramePositions(clip, f, joints, world.data(), p.data());
    if (upright(p)) return true;
  }
  return false;
}

absl::Status Invalid(const std::string& message) { return absl::InvalidArgumentError(message); }

}  // namespace

std::string_view RoleName(Role role) { return kRoleNames[static_cast<int>(role)]; }

std::vector<std::string> RigConventionNames() {
  std::vector<std::string> names;
  for (const Convention& c : Conventions()) names.emplace_back(c.name);
  return names;
}

bool RoleRequired(Role role) {
  switch (role) {
    case Role::kChest: case Role::kNeck: case Role::kHead:
    case Role::kLeftClavicle: case Role::kRightClavicle: case Role::kLeftHand: case Role::kRightHand:
    case Role::kLeftToe: case Role::kRightToe:
      return false;
    default:
      return true;
  }
}

absl::StatusOr<std::map<std::string, std::string>> ReadRigMap(const std::string& path) {
  absl::StatusOr<std::string> text = ReadWholeFile(path);
  if (!text.ok()) return absl::Status(text.status().code(), absl::StrCat(text.status().message(), " (the rig map)"));
  nlohmann::json json = nlohmann::json::parse(*text, nullptr, /*allow_exceptions=*/false);
  if (json.is_discarded() || !json.is_object())
    return Invalid(absl::StrCat(path, ": expected a JSON object of role -> joint name, such as {\"pelvis\": \"Hips\"}"));
  std::map<std::string, std::string> map;
  for (auto it = json.begin(); it != json.end(); ++it) {
    if (std::find_if(kRoleNames.begin(), kRoleNames.end(), [&](const char* r) { return it.key() == r; }) == kRoleNames.end())
      return Invalid(absl::StrCat(path, ": unknown role '", it.key(), "'; expected one of ", absl::StrJoin(kRoleNames, ", ")));
    if (!it.value().is_string())
      return Invalid(absl::StrCat(path, ": role '", it.key(), "': expected a joint name (string), got ", it.value().dump()));
    map[it.key()] = it.value().get<std::string>();
  }
  return map;
}

absl::StatusOr<Rig> FindRig(const Clip& clip, const RigOptions& options) {
  const Skeleton& s = clip.skeleton;
  if (s.num_joints() == 0) return Invalid("not a humanoid skeleton: it has no joints");
  Roles given = NoRoles();
  for (const auto& entry : options.map) {
    const std::string& role = entry.first;
    const std::string& name = entry.second;
    const auto it = std::find_if(kRoleNames.begin(), kRoleNames.end(), [&](const char* r) { return role == r; });
    if (it == kRoleNames.end()) return Invalid(absl::StrCat("rig map: unknown role '", role, "'"));
    const int j = s.Find(name);
    if (j < 0) return Invalid(absl::StrCat("rig map: role '", role, "' names joint '", name, "', which the skeleton does not have"));
    given[it - kRoleNames.begin()] = j;
  }
  // The convention that maps the most roles, over what the map gave.
  Roles best = NoRoles();
  std::string best_name;
  int best_count = -1;
  std::vector<NameParts> names;
  for (const std::string& name : s.names) names.push_back(SplitName(name));
  const NamedTop named_top = FindNamedTop(s, names);
  for (const Convention& c : Conventions()) {
    Roles roles = ByConvention(s, names, c);
    for (int i = 0; i < kNumRoles; ++i)
      if (given[i] >= 0) roles[i] = given[i];
    KeepChainsConsistent(s, roles);
    FillTrunk(s, named_top, roles);
    const int count = CountRoles(roles) - static_cast<int>(MissingRequired(roles).size()) * kNumRoles;
    if (count > best_count) best = roles, best_name = c.name, best_count = count;
  }
  if (!options.map.empty()) best_name = "map+" + best_name;
  std::vector<Role> missing = MissingRequired(best);
  bool structural = false;
  if (!missing.empty() && options.map.empty()) {
    Roles roles = Structural(s, clip);
    if (MissingRequired(roles).empty()) best = roles, best_name = "structural", structural = true, missing.clear();
  }
  if (!missing.empty()) {
    std::vector<std::string> names;
    for (Role r : missing) names.emplace_back(r == Role::kHead ? "neck or head" : std::string(RoleName(r)));
    return Invalid(absl::StrCat("not a humanoid skeleton: no joint for ", absl::StrJoin(names, ", "),
                                options.map.empty() ? " (tried the naming conventions and the structure)"
                                                    : " (after the rig map and the naming conventions)",
                                "; give a rig map (role -> joint name) if it is a humanoid"));
  }
  Rig rig;
  rig.joints = best;
  rig.convention = best_name;
  const std::vector<Vec3> rest = PosePositions(s, nullptr, 0);
  double leg = 0;
  for (int side : {1, 2}) {
    const int th = At(best, LimbRole(side, kThigh)), sh = At(best, LimbRole(side, kShin)), ft = At(best, LimbRole(side, kFoot));
    leg += 0.5 * ((rest[sh] - rest[th]).norm() + (rest[ft] - rest[sh]).norm());
  }
  if (!(leg > 0)) return Invalid("not a humanoid skeleton: its legs have no length (thigh, shin and foot at one point)");
  rig.leg_length = leg;
  if (options.up == "auto") {
    rig.up_axis = DetectUp(s, clip, best);
  } else {
    std::string up = Lower(options.up);
    if (!up.empty() && up[0] == '+') up.erase(0, 1);
    const bool negative = !up.empty() && up[0] == '-';
    if (negative) up.erase(0, 1);
    if (up != "x" && up != "y" && up != "z")
      return Invalid(absl::StrCat("up axis: expected auto, y, z, x, -y, -z or -x, got '", options.up, "'"));
    rig.up_axis = Vec3::Zero();
    rig.up_axis[up[0] - 'x'] = negative ? -1 : 1;
    rig.up_detected = false;
  }
  rig.up = AxisName(rig.up_axis);
  if (structural && !StandsUpright(s, clip, best, rig.up_axis, leg))
    return Invalid(absl::StrCat("not a humanoid skeleton: no joint names a humanoid role (",
                                absl::StrJoin(MissingRequired(NoRoles()), ", ", [](std::string* out, Role r) {
                                  out->append(r == Role::kHead ? "neck or head" : std::string(RoleName(r)));
                                }),
                                "), and its structure does not stand like a person (legs below the pelvis, the "
                                "neck above it along ", rig.up, "); give a rig map if it is a humanoid"));
  // A human leg, hip to ankle, is about 80 cm.
  static const std::array<std::pair<const char*, double>, 5> kUnits = {
      {{"cm", 1}, {"m", 100}, {"mm", 0.1}, {"dm", 10}, {"in", 2.54}}};
  if (options.units == "auto") {
    double best_error = 1e300;
    for (const auto& [name, cm] : kUnits) {
      const double error = std::abs(std::log(leg * cm / 80));
      if (error < best_error) best_error = error, rig.units = name, rig.cm_per_unit = cm;
    }
    if (best_error > std::log(1.4)) rig.units = "custom", rig.cm_per_unit = 80 / leg;
  } else {
    const auto it = std::find_if(kUnits.begin(), kUnits.end(), [&](const auto& u) { return options.units == u.first; });
    if (it == kUnits.end()) return Invalid(absl::StrCat("units: expected auto, cm, m, mm, dm or in, got '", options.units, "'"));
    rig.units = it->first;
    rig.cm_per_unit = it->second;
    rig.units_detected = false;
  }
  return rig;
}

std::string DescribeRig(const Skeleton& skeleton, const Rig& rig) {
  std::string out;
  for (int i = 0; i < kNumRoles; ++i) {
    const int j = rig.joints[i];
    absl::StrAppend(&out, "  ", kRoleNames[i], std::string(16 - std::string_view(kRoleNames[i]).size(), ' '),
                    j >= 0 ? skeleton.names[j] : "-", "\n");
  }
  absl::StrAppend(&out, "convention: ", rig.convention, "\n");
  absl::StrAppend(&out, "units: ", rig.units, rig.units == "custom" ? absl::StrCat(" (", rig.cm_per_unit, " cm per unit)") : "",
                  rig.units_detected ? " (detected from the leg length)" : " (given)", "\n");
  absl::StrAppend(&out, "up axis: ", rig.up, rig.up_detected ? " (detected: feet to head)" : " (given)", "\n");
  absl::StrAppend(&out, "leg length: ", rig.leg_length, " units = ", rig.leg_length * rig.cm_per_unit, " cm\n");
  std::vector<std::string> unmapped;
  for (int j = 0; j < skeleton.num_joints(); ++j)
    if (std::find(rig.joints.begin(), rig.joints.end(), j) == rig.joints.end()) unmapped.push_back(skeleton.names[j]);
  absl::StrAppend(&out, "unmapped joints (", unmapped.size(), "): ", unmapped.empty() ? "none" : absl::StrJoin(unmapped, " "), "\n");
  return out;
}

}  // namespace motionstyle
