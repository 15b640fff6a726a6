// Whitening and colouring: inverse of each other, unit covariance after whitening, and finite
// results for degenerate input.
#include "motionstyle/latent_statistics.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>

namespace motionstyle {
namespace {

// frames x width of correlated random data: Gaussian noise scaled per channel by 1 to 3,
// rotated by a random orthogonal matrix (so every eigenvalue of the covariance is within a
// factor 9 of the largest, well above kEigenvalueFloor), plus an offset.
RowMatrixXf RandomData(int frames, int width, unsigned seed) {
  std::mt19937 random(seed);
  std::normal_distribution<float> normal;
  RowMatrixXf noise(frames, width);
  for (int i = 0; i < frames; ++i)
    for (int j = 0; j < width; ++j) noise(i, j) = normal(random) * (1.0f + 2.0f * j / std::max(1, width - 1));
  Eigen::MatrixXf gaussian(width, width);
  for (int i = 0; i < width; ++i)
    for (int j = 0; j < width; ++j) gaussian(i, j) = normal(random);
  const Eigen::MatrixXf rotation = Eigen::HouseholderQR<Eigen::MatrixXf>(gaussian).householderQ();
  RowMatrixXf out = noise * rotation;
  for (int j = 0; j < width; ++j) out.col(j).array() += 0.5f * j - 3;
  return out;
}

Eigen::MatrixXd Covariance(const RowMatrixXf& x) {
  const Eigen::MatrixXd d = x.cast<double>();
  const Eigen::MatrixXd centred = d.rowwise() - d.colwise().mean();
  return centred.transpose() * centred / static_cast<double>(x.rows());
}

TEST(LatentStatistics, ColouringUndoesWhitening) {
  const RowMatrixXf z = RandomData(500, 16, 1);
  const LatentStatistics s = FitLatentStatistics({&z});
  const RowMatrixXf back = Colour(s, Whiten(s, z));
  EXPECT_LE((back - z).cwiseAbs().maxCoeff(), 1e-4f * std::max(1.0f, z.cwiseAbs().maxCoeff()));
  // whiten and colour are symmetric inverses.
  EXPECT_LE((s.whiten * s.colour - Eigen::MatrixXf::Identity(16, 16)).cwiseAbs().maxCoeff(), 1e-4f);
  EXPECT_LE((s.whiten - s.whiten.transpose()).cwiseAbs().maxCoeff(), 1e-5f);
}

TEST(LatentStatistics, WhitenedDataHasZeroMeanAndIdentityCovariance) {
  const RowMatrixXf z = RandomData(2000, 16, 2);
  const LatentStatistics s = FitLatentStatistics({&z});
  const RowMatrixXf w = Whiten(s, z);
  EXPECT_LE(w.colwise().mean().cwiseAbs().maxCoeff(), 1e-4f);
  EXPECT_LE((Covariance(w) - Eigen::MatrixXd::Identity(16, 16)).cwiseAbs().maxCoeff(), 1e-3);
  // The mean is the data's.
  EXPECT_LE((s.mean - z.colwise().mean()).cwiseAbs().maxCoeff(), 1e-4f);
}

// A direction far weaker than the floor is not blown up to unit variance: its eigenvalue is
// raised to kEigenvalueFloor times the largest, so it whitens to (its variance / that).
TEST(LatentStatistics, WeakDirectionsAreFloored) {
  RowMatrixXf z = RandomData(2000, 8, 5);
  z.col(0) *= 1e-3f;  // variance ~1e-6 of the others': below the 1e-3 floor
  const LatentStatistics s = FitLatentStatistics({&z});
  const Eigen::MatrixXd c = Covariance(Whiten(s, z));
  const Eigen::VectorXd values = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(c).eigenvalues();
  EXPECT_LT(values.minCoeff(), 0.01);  // the weak direction stays weak
  EXPECT_NEAR(values.maxCoeff(), 1.0, 1e-3);
  // Without a floor it is whitened like the rest.
  const LatentStatistics unfloored = FitLatentStatistics({&z}, 0.0f);
  EXPECT_LE((Covariance(Whiten(unfloored, z)) - Eigen::MatrixXd::Identity(8, 8)).cwiseAbs().maxCoeff(), 2e-2);
}

TEST(LatentStatistics, SeveralSequencesArePooled) {
  const RowMatrixXf z = RandomData(600, 8, 3);
  const RowMatrixXf a = z.topRows(250), b = z.bottomRows(350);
  const LatentStatistics pooled = FitLatentStatistics({&a, &b}), whole = FitLatentStatistics({&z});
  EXPECT_LE((pooled.mean - whole.mean).cwiseAbs().maxCoeff(), 1e-5f);
  EXPECT_LE((pooled.whiten - whole.whiten).cwiseAbs().maxCoeff(), 1e-4f);
  EXPECT_LE((pooled.colour - whole.colour).cwiseAbs().maxCoeff(), 1e-4f);
}

TEST(LatentStatistics, RankDeficientInputGivesFiniteMatrices) {
  RowMatrixXf z = RandomData(300, 12, 4);
  z.col(5).setConstant(1.25f);  // a channel that never changes (a ReLU unit that never fires)
  z.col(9) = 2 * z.col(3);      // and one that copies another
  const LatentStatistics s = FitLatentStatistics({&z});
  EXPECT_TRUE(s.mean.allFinite());
  EXPECT_TRUE(s.whiten.allFinite());
  EXPECT_TRUE(s.colour.allFinite());
  const RowMatrixXf w = Whiten(s, z);
  EXPECT_TRUE(w.allFinite());
  // The floor bounds the gain: no whitened channel is amplified beyond 1/sqrt(floor) of the
  // strongest direction's scale.
  EXPECT_LE(w.cwiseAbs().maxCoeff(), 1e3f);
  // Colouring still gives the data back (the degenerate directions carry nothing to lose).
  EXPECT_LE((Colour(s, w) - z).cwiseAbs().maxCoeff(), 1e-3f * std::max(1.0f, z.cwiseAbs().maxCoeff()));

  // All constant: zero covariance.
  const RowMatrixXf constant = RowMatrixXf::Constant(50, 4, 3.0f);
  const LatentStatistics c = FitLatentStatistics({&constant});
  EXPECT_TRUE(c.whiten.allFinite());
  EXPECT_TRUE(c.colour.allFinite());
  EXPECT_TRUE(Whiten(c, constant).allFinite());
  EXPECT_LE((Colour(c, Whiten(c, constant)) - constant).cwiseAbs().maxCoeff(), 1e-4f);

  // A single frame.
  const RowMatrixXf one = z.topRows(1);
  const LatentStatistics o = FitLatentStatistics({&one});
  EXPECT_TRUE(o.whiten.allFinite());
  EXPECT_TRUE(o.colour.allFinite());
}

}  // namespace
}  // namespace motionstyle
