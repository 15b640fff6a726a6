#include "motionstyle/skeleton.h"

namespace motionstyle {

int Skeleton::Find(const std::string& name) const {
  for (int j = 0; j < num_joints(); ++j) {
    if (names[j] == name) return j;
  }
  return -1;
}

std::vector<int> Skeleton::Children(int j) const {
  std::vector<int> children;
  // parents[k] < k, so only later joints can be children.
  for (int k = j + 1; k < num_joints(); ++k) {
    if (parents[k] == j) children.push_back(k);
  }
  return children;
}

void ForwardKinematics(const Skeleton& skeleton, const Quat* rotations, const Vec3* translations,
                       Quat* world_rotations, Vec3* world_positions) {
  // Parents precede their children, so one pass in index order sees every parent finished.
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    const int parent = skeleton.parents[j];
    if (parent < 0) {
      world_rotations[j] = rotations[j];
      world_positions[j] = translations[j];
    } else {
      world_rotations[j] = world_rotations[parent] * rotations[j];
      world_positions[j] = world_positions[parent] + world_rotations[parent] * translations[j];
    }
  }
}

}  // namespace motionstyle
