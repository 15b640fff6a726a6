// Where the hands are, as the converter's gesture term reads them (ConverterOptions::
// keep_gestures): each hand's position relative to its upper arm, in the frame of the joint
// the arm hangs from (the chest, the clavicle's parent) turned as that joint is in the
// layout's reference pose (an upright chest: +Y up), over the arm's length. About (0, -1, 0)
// for an arm hanging down, (0, 1, 0) for one raised straight up, whatever the character's
// proportions, heading or lean.
//
// A style clip's hands are read once (StyleBank::arm_reach, clip and mirror). A source frame
// whose hand is far from every hand of the style clip (a raise, a wave, a point in a walk) is
// a gesture the style has nothing like: the converter keeps the source's own arm there, and
// the source's timing while it lasts (stylizer.h).
#pragma once

#include <array>
#include <vector>

#include <Eigen/Dense>

#include "absl/status/statusor.h"
#include "motionstyle/model.h"

namespace motionstyle {

// Values per frame: left hand x, y, z, then right hand x, y, z.
inline constexpr int kArmReachValues = 6;
using ArmReachRow = Eigen::Matrix<float, 1, kArmReachValues>;
// Column-major: a style's hands are searched a column at a time.
using ArmReachRows = Eigen::Matrix<float, Eigen::Dynamic, kArmReachValues>;

// The two arms of the model's skeleton (its humanoid roles, rig.h): for each, the joints from
// the one below the chest down to the hand (the forearm when the rig has no hand), top-down,
// with each one's row in the layout's rotating joints (-1: not rotating), the rotating rows of
// the joints it hangs from (the root down to the chest), and the arm's length.
struct ArmChains {
  struct Arm {
    std::vector<int> joints;
    std::vector<int> rotating;
    std::vector<int> above;
    Quat frame = Quat::Identity();  // the chest's rotation in the body in the reference pose
    int upper = 0;       // position of the upper arm in `joints`
    double length = 1;   // upper arm to hand in the rest pose
  };
  std::array<Arm, 2> arms;  // left, right
};

// FAILED_PRECONDITION when the model's skeleton has no humanoid rig.
absl::StatusOr<ArmChains> FindArmChains(const Model& model);

// The hands of one pose row (Features::pose: exp-maps from the layout's reference, not
// normalised).
ArmReachRow ArmReach(const FeatureLayout& layout, const ArmChains& chains,
                     const Eigen::Ref<const Eigen::RowVectorXf>& pose);

// Every row of a pose matrix (frames x pose_dim) -> frames x kArmReachValues.
ArmReachRows ArmReachOf(const FeatureLayout& layout, const ArmChains& chains, const RowMatrixXf& poses);

// How much of a gesture arm `arm` (0 left, 1 right) of `reach` is against the style's hands
// `style` (frames x kArmReachValues): 0 when some style frame's hand is within `near` arm
// lengths of it, 1 beyond `far`, a smoothstep between.
float GestureWeight(const ArmReachRows& style, const ArmReachRow& reach, int arm, double near, double far);

// Moves arm `arm` of pose row `pose` toward `own`'s by `weight` in [0, 1] (both pose rows as
// ArmReach reads them): the arm's joints below its top take `own`'s rotations, and its top
// joint the rotation that gives it `own`'s orientation in the body's frame (heading removed)
// on `pose`'s spine, so a raised arm still points up over a stooping chest. Linear in the
// exp-maps, each taken next to `pose`'s.
void MoveArmToward(const FeatureLayout& layout, const ArmChains& chains, int arm, float weight,
                   const Eigen::RowVectorXf& own, Eigen::RowVectorXf* pose);

}  // namespace motionstyle
