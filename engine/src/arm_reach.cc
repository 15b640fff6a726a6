#include "motionstyle/arm_reach.h"

#include <algorithm>
#include <cmath>

#include "absl/container/inlined_vector.h"

#include "motionstyle/model_rig.h"
#include "motionstyle/rotation.h"

namespace motionstyle {
namespace {

// The local rotation of rotating row r of a pose row (exp-maps from the layout's reference).
Quat RotationOf(const FeatureLayout& layout, const Eigen::Ref<const Eigen::RowVectorXf>& pose, int r) {
  return layout.reference[r] * QuatFromExpMap(pose.segment<3>(3 * r).transpose().cast<double>());
}

}  // namespace

absl::StatusOr<ArmChains> FindArmChains(const Model& model) {
  auto rig = ModelRig(model);
  if (!rig.ok()) return rig.status();
  const FeatureLayout& layout = model.layout;
  const Skeleton& skeleton = layout.skeleton;
  std::vector<int> rotating(skeleton.num_joints(), -1);
  for (std::size_t i = 0; i < layout.rotating_joints.size(); ++i) rotating[layout.rotating_joints[i]] = static_cast<int>(i);
  ArmChains chains;
  const Role roles[2][4] = {{Role::kLeftClavicle, Role::kLeftUpperArm, Role::kLeftForearm, Role::kLeftHand},
                            {Role::kRightClavicle, Role::kRightUpperArm, Role::kRightForearm, Role::kRightHand}};
  for (int a = 0; a < 2; ++a) {
    ArmChains::Arm& arm = chains.arms[a];
    const int upper = rig->joint(roles[a][1]);
    const int end = rig->joint(roles[a][3]) >= 0 ? rig->joint(roles[a][3]) : rig->joint(roles[a][2]);
    const int top = rig->joint(roles[a][0]) >= 0 ? rig->joint(roles[a][0]) : upper;
    if (upper < 0 || end < 0) return absl::FailedPreconditionError("the model's rig has no upper arm or forearm");
    for (int j = end; j >= 0; j = skeleton.parents[j]) {
      arm.joints.push_back(j);
      if (j == top) break;
    }
    std::reverse(arm.joints.begin(), arm.joints.end());
    if (arm.joints.front() != top) return absl::FailedPreconditionError("the model's hand does not hang from its clavicle");
    arm.upper = static_cast<int>(std::find(arm.joints.begin(), arm.joints.end(), upper) - arm.joints.begin());
    double length = 0;
    for (std::size_t i = arm.upper + 1; i < arm.joints.size(); ++i) length += skeleton.offsets[arm.joints[i]].norm();
    arm.length = length > 1e-9 ? length : 1;
    for (int j : arm.joints) arm.rotating.push_back(rotating[j]);
    for (int j = skeleton.parents[top]; j >= 0; j = skeleton.parents[j])
      if (rotating[j] >= 0) arm.above.insert(arm.above.begin(), rotating[j]);
    for (int r : arm.above) arm.frame = arm.frame * layout.reference[r];
  }
  return chains;
}

ArmReachRow ArmReach(const FeatureLayout& layout, const ArmChains& chains,
                     const Eigen::Ref<const Eigen::RowVectorXf>& pose) {
  // Both arms' local rotations (RotationOf) from their exp maps in one batch.
  absl::InlinedVector<float, 3 * 16> exp_maps;
  for (const ArmChains::Arm& arm : chains.arms)
    for (int r : arm.rotating)
      if (r >= 0) exp_maps.insert(exp_maps.end(), pose.data() + 3 * r, pose.data() + 3 * r + 3);
  absl::InlinedVector<Quat, 16> local(exp_maps.size() / 3);
  QuatsFromExpMaps(static_cast<int>(local.size()), exp_maps.data(), local.data());
  std::size_t next = 0;
  ArmReachRow out;
  for (int a = 0; a < 2; ++a) {
    const ArmChains::Arm& arm = chains.arms[a];
    // Forward kinematics from the joint the arm hangs from (identity, at the origin).
    Quat rotation = Quat::Identity();
    Vec3 position = Vec3::Zero(), shoulder = Vec3::Zero();
    for (std::size_t i = 0; i < arm.joints.size(); ++i) {
      position += rotation * layout.skeleton.offsets[arm.joints[i]];
      if (static_cast<int>(i) == arm.upper) shoulder = position;
      const int r = arm.rotating[i];
      if (r >= 0) rotation = rotation * (layout.reference[r] * local[next++]);
    }
    out.segment<3>(3 * a) = (arm.frame * (position - shoulder) / arm.length).cast<float>().transpose();
  }
  return out;
}

ArmReachRows ArmReachOf(const FeatureLayout& layout, const ArmChains& chains, const RowMatrixXf& poses) {
  ArmReachRows out(poses.rows(), kArmReachValues);
  for (Eigen::Index f = 0; f < poses.rows(); ++f) out.row(f) = ArmReach(layout, chains, poses.row(f));
  return out;
}

void MoveArmToward(const FeatureLayout& layout, const ArmChains& chains, int arm, float weight,
                   const Eigen::RowVectorXf& own, Eigen::RowVectorXf* pose) {
  const ArmChains::Arm& a = chains.arms[arm];
  Quat styled_above = Quat::Identity(), own_above = Quat::Identity();
  for (int r : a.above) {
    styled_above = styled_above * RotationOf(layout, *pose, r);
    own_above = own_above * RotationOf(layout, own, r);
  }
  for (std::size_t i = 0; i < a.joints.size(); ++i) {
    const int r = a.rotating[i];
    if (r < 0) continue;
    Eigen::Vector3f target = own.segment<3>(3 * r).transpose();
    const Vec3 current = pose->segment<3>(3 * r).transpose().cast<double>();
    if (i == 0) {
      const Quat top = styled_above.inverse() * own_above * RotationOf(layout, own, r);
      target = ContinuousExpMap(layout.reference[r].inverse() * top, current).cast<float>();
    } else {
      target = ContinuousExpMap(QuatFromExpMap(target.cast<double>()), current).cast<float>();
    }
    pose->segment<3>(3 * r) += weight * (target.transpose() - pose->segment<3>(3 * r));
  }
}

float GestureWeight(const ArmReachRows& style, const ArmReachRow& reach, int arm, double near, double far) {
  if (style.rows() == 0) return 0;
  const int c = 3 * arm;
  const float nearest = ((style.col(c).array() - reach[c]).square() + (style.col(c + 1).array() - reach[c + 1]).square() +
                         (style.col(c + 2).array() - reach[c + 2]).square())
                            .minCoeff();
  const double x = std::clamp((std::sqrt(static_cast<double>(nearest)) - near) / (far - near), 0.0, 1.0);
  return static_cast<float>(x * x * (3 - 2 * x));
}

}  // namespace motionstyle
