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

namespace {
template <typename Joints>
void ForwardKinematicsOf(const Skeleton& skeleton, const Joints& joints, const Quat* rotations, const Vec3* translations,
                         Quat* world_rotations, Vec3* world_positions) {
  // Parents precede their children, so one pass in index order sees every parent finished.
  for (int j : joints) {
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

// 0, 1, ..., n - 1 without a vector.
struct AllJoints {
  int n;
  struct It {
    int j;
    int operator*() const { return j; }
    It& operator++() { return ++j, *this; }
    bool operator!=(const It& o) const { return j != o.j; }
  };
  It begin() const { return {0}; }
  It end() const { return {n}; }
};
}  // namespace

std::vector<int> WithAncestors(const Skeleton& skeleton, const std::vector<int>& joints) {
  std::vector<bool> read(skeleton.num_joints(), false);
  for (int start : joints)
    for (int k = start; k >= 0 && !read[k]; k = skeleton.parents[k]) read[k] = true;
  std::vector<int> out;
  for (int j = 0; j < skeleton.num_joints(); ++j)
    if (read[j]) out.push_back(j);
  return out;
}

void ForwardKinematics(const Skeleton& skeleton, const Quat* rotations, const Vec3* translations,
                       Quat* world_rotations, Vec3* world_positions) {
  ForwardKinematicsOf(skeleton, AllJoints{skeleton.num_joints()}, rotations, translations, world_rotations,
                      world_positions);
}

void ForwardKinematics(const Skeleton& skeleton, const std::vector<int>& joints, const Quat* rotations,
                       const Vec3* translations, Quat* world_rotations, Vec3* world_positions) {
  ForwardKinematicsOf(skeleton, joints, rotations, translations, world_rotations, world_positions);
}

}  // namespace motionstyle
