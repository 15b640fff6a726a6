// How a skeleton's poses become network features: which joint carries the trajectory,
// which joints' rotations are features, how the heading is found, and the reference
// orientation each exp-map is taken relative to. A model stores its layout.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "motionstyle/clip.h"
#include "motionstyle/skeleton.h"

namespace motionstyle {

// World up is +Y (the BVH convention); the ground plane is XZ. A heading of 0 faces +Z.
inline const Vec3 kUp = Vec3::UnitY();

struct FeatureLayout {
  Skeleton skeleton;
  double frame_rate = 30;
  // The pelvis: the first joint, going down from the root, with more than one child. Its
  // ancestors (for example a static "joint_Root") are folded into it.
  int trajectory_joint = 0;
  // The trajectory joint and every joint below it, in skeleton order; each contributes 3
  // feature columns. Leaf joints are kept: their rotation moves no joint of the skeleton but
  // does turn a skinned head, hand or toe in the user's engine.
  std::vector<int> rotating_joints;
  // For each rotating joint, the rotation its exp-map is measured from (the training data's
  // mean local rotation; heading-free for the trajectory joint). Measuring from the mean
  // keeps joints that rest near 180 degrees (a leg hanging from a +X-pointing pelvis) away
  // from the exp-map branch cut, so every clip picks the same branch.
  std::vector<Quat> reference;
  // The trajectory joint's local "left" direction: the offset from its right child to its
  // left child (the hips), so heading works whatever way the pelvis' local axes point.
  Vec3 lateral_axis = Vec3::UnitX();
  // Left/right partner of every joint (itself for joints on the mid-line).
  std::vector<int> mirror_partner;

  int pose_dim() const { return 3 * static_cast<int>(rotating_joints.size()); }
};

// The pelvis of `skeleton`: the first joint, going down from the root, with more than one
// child (the last joint of a single chain). MakeFeatureLayout makes it the trajectory joint;
// it and its ancestors carry the root's motion rather than bones.
int FindTrajectoryJoint(const Skeleton& skeleton);

// A layout for `skeleton` with identity references. `mirror_names` optionally pairs joints
// by name ({"LeftArm", "RightArm"}, ...); otherwise pairs come from the usual conventions
// (_L/_R, .L/.R, Left/Right, L/R prefixes before a capital). Errors name what is wrong
// (no joints, a joint with an unpaired partner, a mirror pair whose parents do not pair).
absl::StatusOr<FeatureLayout> MakeFeatureLayout(
    const Skeleton& skeleton, double frame_rate,
    const std::vector<std::pair<std::string, std::string>>& mirror_names = {});

// Sets layout->reference to the mean (chordal L2 mean) local rotation of each rotating joint
// over every frame of `clips`, with the heading taken out of the trajectory joint.
void FitReference(const std::vector<const Clip*>& clips, FeatureLayout* layout);

// The heading (radians about +Y, 0 facing +Z) of a world rotation of the trajectory joint:
// the direction "left x up" of its lateral axis, projected on the ground.
double HeadingOf(const FeatureLayout& layout, const Quat& world_rotation);

// The same motion with the trajectory joint's ancestors at rest (identity rotation, offset
// translation) and their motion folded into the trajectory joint, so it alone carries the
// root. (Some exporters move a "joint_Root" above the hips in a few clips.)
Clip FoldTrajectoryAncestors(const FeatureLayout& layout, const Clip& clip);

// Sum of the offsets of the trajectory joint's ancestors: where, below ancestors at rest,
// the trajectory joint's local translation starts from.
Vec3 TrajectoryAncestorsOffset(const FeatureLayout& layout);

// The BVH channel layout clips of this layout are written in by default (Frame Time 1 /
// frame rate): Xposition Yposition Zposition Zrotation Xrotation Yrotation on the trajectory
// joint and its ancestors (they carry the root's motion), Zrotation Xrotation Yrotation on
// every other joint (the order the bundled data's exporter writes).
Bvh DefaultChannelLayout(const FeatureLayout& layout);

// Joints of `clip` whose name or parent differ from the layout's, as text ("" when it
// matches): "joint 3: expected 'Chest' (parent 'Spine'), got 'Spine1' (parent 'Spine')".
std::string DescribeSkeletonMismatch(const FeatureLayout& layout, const Skeleton& skeleton);

}  // namespace motionstyle
