#include "turn_classifier.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "motionstyle/features.h"
#include "motionstyle/mirror.h"
#include "motionstyle/motion_codec.h"

namespace motionstyle::testing {
namespace {

constexpr double kWindowSeconds = 1.1;  // about one gait cycle of a walk

Features FeaturesOrThrow(const Model& model, const Clip& clip) {
  auto f = ModelFeatures(model, clip);
  if (!f.ok()) throw std::runtime_error(std::string(f.status().message()));
  return *std::move(f);
}

}  // namespace

Eigen::MatrixXd TurnClassifier::WindowedAsymmetry(const Clip& clip) const {
  const Clip at_rate = Resample(clip, model_->layout.frame_rate);
  const Features f = FeaturesOrThrow(*model_, at_rate);
  const Features m = FeaturesOrThrow(*model_, MirrorClip(MakeMirror(model_->layout), model_->layout, at_rate));
  const Eigen::MatrixXd asymmetry = (f.pose - m.pose).cast<double>();
  const int n = static_cast<int>(asymmetry.rows());
  const int window = std::min(n, static_cast<int>(std::lround(kWindowSeconds * model_->layout.frame_rate)));
  Eigen::MatrixXd out(n - window + 1, asymmetry.cols());
  for (int i = 0; i + window <= n; ++i) out.row(i) = asymmetry.middleRows(i, window).colwise().mean();
  return out;
}

double TurnClassifier::RootTurn(const Model& model, const Clip& clip) {
  return FeaturesOrThrow(model, clip).trajectory.col(kHeadingChange).sum();
}

TurnClassifier TurnClassifier::Fit(const Model& model, const std::vector<const Clip*>& turns,
                                   const std::vector<const Clip*>& straight) {
  TurnClassifier c(model);
  c.direction_ = Eigen::VectorXd::Zero(model.layout.pose_dim());
  int used = 0;
  for (const Clip* clip : turns) {
    const double turn = RootTurn(model, *clip);
    if (std::abs(turn) < 0.8) continue;
    c.direction_ += (turn > 0 ? 1 : -1) * c.WindowedAsymmetry(*clip).colwise().mean().transpose();
    ++used;
  }
  if (used == 0) throw std::invalid_argument("no turning clip to fit the turn classifier");
  c.direction_ /= c.direction_.norm();
  std::vector<double> scores;
  for (const Clip* clip : straight) scores.push_back(std::abs(c.Score(*clip)));
  std::sort(scores.begin(), scores.end());
  c.threshold_ = scores.empty() ? 0 : scores[static_cast<std::size_t>(0.95 * (scores.size() - 1))];
  return c;
}

double TurnClassifier::Score(const Clip& clip) const {
  const Eigen::VectorXd s = WindowedAsymmetry(clip) * direction_;
  return std::abs(s.maxCoeff()) > std::abs(s.minCoeff()) ? s.maxCoeff() : s.minCoeff();
}

int TurnClassifier::Direction(const Clip& clip) const {
  const double s = Score(clip);
  return s > threshold_ ? 1 : s < -threshold_ ? -1 : 0;
}

}  // namespace motionstyle::testing
