#include "motionstyle/latent_statistics.h"

#include <Eigen/Eigenvalues>

namespace motionstyle {

LatentStatistics FitLatentStatistics(const std::vector<const RowMatrixXf*>& sequences, float eigenvalue_floor) {
  const Eigen::Index width = sequences.front()->cols();
  Eigen::Index frames = 0;
  Eigen::RowVectorXd sum = Eigen::RowVectorXd::Zero(width);
  for (const RowMatrixXf* s : sequences) {
    sum += s->cast<double>().colwise().sum();
    frames += s->rows();
  }
  const Eigen::RowVectorXd mean = sum / static_cast<double>(frames);
  Eigen::MatrixXd covariance = Eigen::MatrixXd::Zero(width, width);
  for (const RowMatrixXf* s : sequences) {
    const Eigen::MatrixXd centred = s->cast<double>().rowwise() - mean;
    covariance.noalias() += centred.transpose() * centred;
  }
  covariance /= static_cast<double>(frames);
  return LatentStatisticsFromMoments(mean, covariance, eigenvalue_floor);
}

LatentStatistics LatentStatisticsFromMoments(const Eigen::RowVectorXd& mean, const Eigen::MatrixXd& covariance,
                                             float eigenvalue_floor) {
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(covariance);
  const Eigen::VectorXd values =
      eigen.eigenvalues().cwiseMax(eigenvalue_floor * std::max(eigen.eigenvalues().maxCoeff(), 1e-12));
  const Eigen::MatrixXd& vectors = eigen.eigenvectors();
  LatentStatistics out;
  out.mean = mean.cast<float>();
  out.whiten = (vectors * values.cwiseSqrt().cwiseInverse().asDiagonal() * vectors.transpose()).cast<float>();
  out.colour = (vectors * values.cwiseSqrt().asDiagonal() * vectors.transpose()).cast<float>();
  return out;
}

RowMatrixXf Whiten(const LatentStatistics& statistics, const RowMatrixXf& z) {
  return (z.rowwise() - statistics.mean) * statistics.whiten;
}

RowMatrixXf Colour(const LatentStatistics& statistics, const RowMatrixXf& x) {
  return (x * statistics.colour).rowwise() + statistics.mean;
}

}  // namespace motionstyle
