// Mirroring a clip across the world's sagittal plane (x -> -x), left and right swapped.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "motionstyle/clip.h"
#include "motionstyle/feature_layout.h"

namespace motionstyle {

// The per-joint reflections that mirroring needs. Mirroring maps joint j's world rotation R
// to M R A_j on its partner, where M = diag(-1, 1, 1) and A_j = Rref(j)^T M Rref(partner(j))
// for the layout's reference pose Rref facing +Z. A_j relates the local axes of a joint and
// of its partner, which differ per joint on real skeletons (right-side offsets are the
// negation of left ones in some axes only). A_j is snapped to the nearest signed permutation
// when within 0.2 of one, so a slightly asymmetric reference pose still mirrors exactly.
struct Mirror {
  std::vector<int> partner;
  std::vector<Eigen::Matrix3d> reflection;  // A_j, one per joint
  // What MirrorClip applies, per joint: the reflection on the left (M for the root, its
  // parent's A^T otherwise; positions) and, negated into rotations, the left and right
  // factors of its rotation (computed once here: a stream mirrors every message).
  std::vector<Eigen::Matrix3d> left_reflection;
  std::vector<Quat> left, right;
};

Mirror MakeMirror(const FeatureLayout& layout);

// `clip` (on the layout's skeleton) mirrored. Mirror(Mirror(x)) == x up to rounding, and
// world joint positions are reflected onto the partner joints for a symmetric skeleton.
Clip MirrorClip(const Mirror& mirror, const FeatureLayout& layout, const Clip& clip);

}  // namespace motionstyle
