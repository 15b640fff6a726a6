// A pose-only reading of whether a walk turns, for checking that stylisation keeps a turn
// in the body and not only in the root path.
//
// The score looks at the antisymmetric part of the pose (the pose features minus those of
// the mirrored clip) averaged over about one gait cycle: straight walking is asymmetric only
// within a cycle (left step, right step), a turn leans and steps to one side for longer. It
// is projected on the direction that separates left from right turns in real clips, and the
// extreme over the clip is kept. The root is never read.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "motionstyle/clip.h"
#include "motionstyle/model.h"

namespace motionstyle::testing {

class TurnClassifier {
 public:
  // From clips whose root turns by more than 0.8 rad (the direction taken from the root's
  // heading, not the file name) and straight walks: the discriminating direction, and a
  // threshold at the 95th percentile of the straight walks' |score|.
  static TurnClassifier Fit(const Model& model, const std::vector<const Clip*>& turns,
                            const std::vector<const Clip*>& straight);

  // Signed score: positive reads as a left turn. Clips on the model's skeleton.
  double Score(const Clip& clip) const;
  // +1 (left), -1 (right) or 0 (straight).
  int Direction(const Clip& clip) const;
  double threshold() const { return threshold_; }

  // The root's total heading change over the clip (radians, positive left): ground truth.
  static double RootTurn(const Model& model, const Clip& clip);

 private:
  TurnClassifier(const Model& model) : model_(&model) {}
  Eigen::MatrixXd WindowedAsymmetry(const Clip& clip) const;

  const Model* model_;
  Eigen::VectorXd direction_;
  double threshold_ = 0;
};

}  // namespace motionstyle::testing
