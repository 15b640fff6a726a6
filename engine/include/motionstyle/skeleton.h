// A character's skeleton and forward kinematics.
#pragma once

#include <string>
#include <vector>

#include "motionstyle/rotation.h"

namespace motionstyle {

struct Skeleton {
  std::vector<std::string> names;   // unique joint names
  std::vector<int> parents;         // parents[j] < j; -1 for the root (joint 0)
  std::vector<Vec3> offsets;        // rest translation of each joint in its parent's frame
  std::vector<bool> has_end_site;   // the joint ends in a BVH End Site
  std::vector<Vec3> end_sites;      // End Site offset in the joint's frame (zero when none)

  int num_joints() const { return static_cast<int>(names.size()); }
  // Index of the joint called `name`, or -1.
  int Find(const std::string& name) const;
  // Children of joint j, in index order.
  std::vector<int> Children(int j) const;
};

// World transforms of one pose. `rotations` and `translations` are local (per joint, in the
// parent's frame), `num_joints` long each. Outputs are filled for every joint.
void ForwardKinematics(const Skeleton& skeleton, const Quat* rotations, const Vec3* translations,
                       Quat* world_rotations, Vec3* world_positions);

// `joints` (entries below 0 ignored) and all their ancestors, ascending: the joints the
// subset ForwardKinematics below needs to place them.
std::vector<int> WithAncestors(const Skeleton& skeleton, const std::vector<int>& joints);

// The same for the joints in `joints` only (ascending, each one's parent listed too): the
// others' outputs are left as they were. For callers that read a few joints of a large rig.
void ForwardKinematics(const Skeleton& skeleton, const std::vector<int>& joints, const Quat* rotations,
                       const Vec3* translations, Quat* world_rotations, Vec3* world_positions);

}  // namespace motionstyle
