#include "motionstyle/normalisation.h"

namespace motionstyle {

RowMatrixXf Normalisation::Apply(const RowMatrixXf& x) const {
  return ((x.rowwise() - mean.transpose()).array().rowwise() / scale.transpose().array()).matrix();
}

RowMatrixXf Normalisation::Undo(const RowMatrixXf& x) const {
  return ((x.array().rowwise() * scale.transpose().array()).rowwise() + mean.transpose().array()).matrix();
}

Normalisation FitNormalisation(const std::vector<const RowMatrixXf*>& data, int group_size, float min_scale) {
  const int dim = data.empty() ? 0 : static_cast<int>(data[0]->cols());
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(dim), sum_squares = Eigen::VectorXd::Zero(dim);
  double rows = 0;
  for (const RowMatrixXf* m : data) {
    const Eigen::MatrixXd d = m->cast<double>();
    sum += d.colwise().sum().transpose();
    sum_squares += d.array().square().colwise().sum().matrix().transpose();
    rows += d.rows();
  }
  Normalisation n;
  const Eigen::VectorXd mean = sum / std::max(rows, 1.0);
  const Eigen::VectorXd variance = (sum_squares / std::max(rows, 1.0) - mean.cwiseProduct(mean)).cwiseMax(0.0);
  n.mean = mean.cast<float>();
  n.scale.resize(dim);
  for (int begin = 0; begin < dim; begin += group_size) {
    const int size = std::min(group_size, dim - begin);
    const double scale = std::sqrt(variance.segment(begin, size).mean());
    n.scale.segment(begin, size).setConstant(std::max(static_cast<float>(scale), min_scale));
  }
  return n;
}

}  // namespace motionstyle
