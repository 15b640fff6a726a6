// Per-channel standardisation of features with training-set statistics.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "motionstyle/autoencoder.h"

namespace motionstyle {

struct Normalisation {
  Eigen::VectorXf mean;   // per feature channel
  Eigen::VectorXf scale;  // per-channel standard deviation, at least the fit's floor

  // x -> (x - mean) / scale, row by row.
  RowMatrixXf Apply(const RowMatrixXf& x) const;
  // The inverse of Apply.
  RowMatrixXf Undo(const RowMatrixXf& x) const;
};

// Mean per channel, and one scale per group of `group_size` consecutive channels (3 for the
// exp-map of a joint): the root mean square of the group's standard deviations, at least
// `min_scale`. A shared scale per joint keeps exp-maps isotropic, so the loss weighs a
// rotation by its angle whatever its axis, and a hinge joint's nearly still off-axis
// components (the knee's twist) are not blown up into the loss.
Normalisation FitNormalisation(const std::vector<const RowMatrixXf*>& data, int group_size, float min_scale);

}  // namespace motionstyle
