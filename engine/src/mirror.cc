#include "motionstyle/mirror.h"

namespace motionstyle {
namespace {

const Eigen::Matrix3d kReflectX = Eigen::Vector3d(-1, 1, 1).asDiagonal();

// The signed permutation nearest to `a` when every entry is within `tolerance` of it;
// otherwise `a` itself.
Eigen::Matrix3d SnapToSignedPermutation(const Eigen::Matrix3d& a, double tolerance) {
  Eigen::Matrix3d snapped = Eigen::Matrix3d::Zero();
  for (int r = 0; r < 3; ++r) {
    Eigen::Index c;
    a.row(r).cwiseAbs().maxCoeff(&c);
    snapped(r, c) = a(r, c) > 0 ? 1 : -1;
  }
  const bool is_permutation = (snapped.cwiseAbs().colwise().sum().array() == 1).all();
  return is_permutation && (snapped - a).cwiseAbs().maxCoeff() <= tolerance ? snapped : a;
}

// World rotations of the layout's reference pose, facing +Z.
std::vector<Eigen::Matrix3d> ReferenceWorldRotations(const FeatureLayout& layout) {
  const Skeleton& s = layout.skeleton;
  std::vector<Quat> local(s.num_joints(), Quat::Identity());
  for (std::size_t i = 0; i < layout.rotating_joints.size(); ++i) local[layout.rotating_joints[i]] = layout.reference[i];
  std::vector<Eigen::Matrix3d> world(s.num_joints());
  for (int j = 0; j < s.num_joints(); ++j) {
    const Eigen::Matrix3d r = local[j].toRotationMatrix();
    world[j] = s.parents[j] < 0 ? r : world[s.parents[j]] * r;
  }
  return world;
}

}  // namespace

Mirror MakeMirror(const FeatureLayout& layout) {
  const std::vector<Eigen::Matrix3d> reference = ReferenceWorldRotations(layout);
  Mirror mirror;
  mirror.partner = layout.mirror_partner;
  mirror.reflection.resize(reference.size());
  for (std::size_t j = 0; j < reference.size(); ++j) {
    const std::size_t m = mirror.partner[j];
    if (m < j) continue;  // set together with its partner below
    const Eigen::Matrix3d a = SnapToSignedPermutation(reference[j].transpose() * kReflectX * reference[m], 0.2);
    mirror.reflection[j] = a;
    mirror.reflection[m] = a.transpose();  // A_m = A_j^T exactly, so mirroring twice is identity
  }
  // World rotation R maps to M R A_j; for a child, the parent's A cancels into A_p^T. Both
  // factors are reflections (determinant -1), so their negations are rotations and
  // left R A_j = (-left) R (-A_j): two quaternion products a joint and frame.
  const Skeleton& s = layout.skeleton;
  for (int j = 0; j < s.num_joints(); ++j) {
    const int p = s.parents[j];
    mirror.left_reflection.push_back(p < 0 ? kReflectX : mirror.reflection[p].transpose());
    mirror.left.push_back(Quat(Eigen::Matrix3d(-mirror.left_reflection.back())));
    mirror.right.push_back(Quat(Eigen::Matrix3d(-mirror.reflection[j])));
  }
  return mirror;
}

Clip MirrorClip(const Mirror& mirror, const FeatureLayout& layout, const Clip& clip) {
  const Clip folded = FoldTrajectoryAncestors(layout, clip);
  Clip out = folded;
  const Skeleton& s = layout.skeleton;
  const int t = layout.trajectory_joint;
  const Vec3 ancestors_offset = TrajectoryAncestorsOffset(layout);

  for (int f = 0; f < folded.num_frames; ++f) {
    for (int j = 0; j < s.num_joints(); ++j) {
      const int m = mirror.partner[j];
      out.rotation(f, m) = (mirror.left[j] * folded.rotation(f, j) * mirror.right[j]).normalized();
      if (j == t) {
        out.translation(f, m) = kReflectX * (ancestors_offset + folded.translation(f, j)) - ancestors_offset;
      } else {
        out.translation(f, m) = mirror.left_reflection[j] * folded.translation(f, j);
      }
    }
  }
  return out;
}

}  // namespace motionstyle
