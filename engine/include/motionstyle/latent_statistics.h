// Whitening and colouring of latent sequences: the statistics half of the style converter.
//
// Whitening removes a sequence's mean and covariance, so what remains is its "content" up to
// a rotation; colouring with another sequence's statistics gives it that sequence's manner.
// Both use the symmetric (ZCA) square roots, which keep whitened sequences of different clips
// on the same axes, as the patch search needs.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "motionstyle/autoencoder.h"

namespace motionstyle {

struct LatentStatistics {
  Eigen::RowVectorXf mean;  // 1 x latent
  Eigen::MatrixXf whiten;   // latent x latent, symmetric: (z - mean) * whiten has unit covariance
  Eigen::MatrixXf colour;   // its inverse: x * colour + mean
};

// Eigenvalues of the covariance are floored at this fraction of the largest before the
// square roots are taken. Latent channels that a clip barely uses (or ReLU units that never
// fire for it) would otherwise be divided by almost zero and turn rounding noise into
// content; 1e-3 keeps every whitened channel within a factor ~30 of the strongest.
inline constexpr float kEigenvalueFloor = 1e-3f;

// Mean and covariance over every frame of `sequences` (frames x latent, equal widths, at
// least one frame in all), and the whitening and colouring matrices from its symmetric
// eigendecomposition.
LatentStatistics FitLatentStatistics(const std::vector<const RowMatrixXf*>& sequences,
                                     float eigenvalue_floor = kEigenvalueFloor);

// The same from a mean (1 x latent) and covariance (latent x latent) already at hand: a
// stream's running estimate.
LatentStatistics LatentStatisticsFromMoments(const Eigen::RowVectorXd& mean, const Eigen::MatrixXd& covariance,
                                             float eigenvalue_floor = kEigenvalueFloor);

// (z - mean) * whiten, row by row.
RowMatrixXf Whiten(const LatentStatistics& statistics, const RowMatrixXf& z);

// x * colour + mean, row by row.
RowMatrixXf Colour(const LatentStatistics& statistics, const RowMatrixXf& x);

}  // namespace motionstyle
