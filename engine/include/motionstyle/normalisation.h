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

// Mean and standard deviation over every row of every matrix. A channel that barely moves
// in the data (a toe that is never animated) gets `min_scale` instead of a tiny deviation,
// so noise in it is not amplified into the loss.
Normalisation FitNormalisation(const std::vector<const RowMatrixXf*>& data, float min_scale);

}  // namespace motionstyle
