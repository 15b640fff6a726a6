#include "motionstyle/style_distance.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "absl/strings/str_cat.h"

namespace motionstyle {
namespace {

int WindowFrames(double frame_rate, const StyleDistanceOptions& options) {
  return FramesIn(options.window_seconds, frame_rate);
}

absl::Status CheckOptions(const StyleDistanceOptions& o) {
  if (!(o.window_seconds > 0) || o.samples_per_window < 1 || !(o.window_step_seconds > 0) ||
      !(o.velocity_seconds > 0) || o.components < 1)
    return absl::InvalidArgumentError(
        "style distance options must be positive (window, samples, step, velocity time, components)");
  return absl::OkStatus();
}

// Symmetric square root of a symmetric positive semi-definite matrix, negative rounding
// clamped to 0.
Eigen::MatrixXd SymmetricSqrt(const Eigen::MatrixXd& m) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(m);
  const Eigen::VectorXd roots = solver.eigenvalues().cwiseMax(0).cwiseSqrt();
  return solver.eigenvectors() * roots.asDiagonal() * solver.eigenvectors().transpose();
}

// Sums of samples and of their outer products: a Gaussian fit that samples can be added to
// and taken away from (leave-one-out).
struct Moments {
  Eigen::VectorXd sum;
  Eigen::MatrixXd outer;
  double count = 0;

  static Moments Of(const Eigen::MatrixXd& samples) {
    return {samples.colwise().sum().transpose(), samples.transpose() * samples, static_cast<double>(samples.rows())};
  }
  Moments operator-(const Moments& other) const { return {sum - other.sum, outer - other.outer, count - other.count}; }
  Moments& operator+=(const Moments& other) {
    sum += other.sum, outer += other.outer, count += other.count;
    return *this;
  }
  Gaussian Fit() const {
    Gaussian g;
    g.mean = sum / count;
    g.covariance = outer / count - g.mean * g.mean.transpose();
    g.covariance = 0.5 * (g.covariance + g.covariance.transpose());
    return g;
  }
};

// Every set's windows stacked: one matrix of features per clip, or the error naming the clip.
absl::StatusOr<std::vector<Eigen::MatrixXd>> SetFeatures(const FeatureLayout& layout, const std::vector<const Clip*>& clips,
                                                         const char* set, const StyleDistanceOptions& options) {
  std::vector<Eigen::MatrixXd> features;
  for (std::size_t i = 0; i < clips.size(); ++i) {
    auto f = PoseWindowFeatures(layout, *clips[i], options);
    if (!f.ok()) return absl::InvalidArgumentError(absl::StrCat(set, " clip ", i, ": ", f.status().message()));
    features.push_back(*std::move(f));
  }
  return features;
}

Gaussian PooledFit(const std::vector<Eigen::MatrixXd>& features) {
  Moments total = Moments::Of(features[0]);
  for (std::size_t i = 1; i < features.size(); ++i) total += Moments::Of(features[i]);
  return total.Fit();
}

Eigen::MatrixXd Project(const StyleReference& reference, const Eigen::MatrixXd& features) {
  return (features.rowwise() - reference.centre) * reference.basis;
}

}  // namespace

int MinimumStyleFrames(double frame_rate, const StyleDistanceOptions& options) {
  return 2 * WindowFrames(frame_rate, options);
}

absl::StatusOr<Eigen::MatrixXd> PoseWindowFeatures(const FeatureLayout& layout, const Clip& clip,
                                                   const StyleDistanceOptions& options) {
  if (absl::Status s = CheckOptions(options); !s.ok()) return s;
  if (const std::string mismatch = DescribeSkeletonMismatch(layout, clip.skeleton); !mismatch.empty())
    return absl::InvalidArgumentError("not the model's skeleton: " + mismatch);
  if (!(clip.frame_rate > 0)) return absl::InvalidArgumentError("the frame rate must be positive");
  const int minimum = MinimumStyleFrames(clip.frame_rate, options);
  if (clip.num_frames < minimum)
    return absl::InvalidArgumentError(absl::StrCat(clip.num_frames, " frames (", clip.num_frames / clip.frame_rate,
                                                   " s); the style distance needs at least ", minimum, " (",
                                                   minimum / clip.frame_rate, " s)"));
  const int pelvis = layout.trajectory_joint;
  std::vector<int> joints;
  for (int j : layout.rotating_joints)
    if (j != pelvis && (options.joints.empty() ||
                        std::find(options.joints.begin(), options.joints.end(), j) != options.joints.end()))
      joints.push_back(j);
  if (joints.empty()) return absl::InvalidArgumentError("options.joints names no rotating joint below the pelvis");
  const int n = clip.num_joints(), frames = clip.num_frames, width = 3 * static_cast<int>(joints.size());

  // Root-relative positions in each frame's heading frame, one row per frame.
  Eigen::MatrixXd positions(frames, width);
  std::vector<Quat> world_rotations(n);
  std::vector<Vec3> world_positions(n);
  for (int f = 0; f < frames; ++f) {
    ForwardKinematics(clip.skeleton, &clip.rotations[static_cast<std::size_t>(f) * n],
                      &clip.translations[static_cast<std::size_t>(f) * n], world_rotations.data(),
                      world_positions.data());
    const Quat to_heading = QuatFromAxisAngle(kUp, -HeadingOf(layout, world_rotations[pelvis]));
    for (std::size_t k = 0; k < joints.size(); ++k)
      positions.block<1, 3>(f, 3 * k) = (to_heading * (world_positions[joints[k]] - world_positions[pelvis])).transpose();
  }
  // Velocities as displacements over velocity_seconds: central differences, one-sided at the ends.
  Eigen::MatrixXd velocities(frames, width);
  const double scale = clip.frame_rate * options.velocity_seconds;
  for (int f = 0; f < frames; ++f) {
    const int a = std::max(0, f - 1), b = std::min(frames - 1, f + 1);
    velocities.row(f) = (positions.row(b) - positions.row(a)) * (scale / (b - a));
  }

  const int window = WindowFrames(clip.frame_rate, options);
  const int stride = FramesIn(options.window_step_seconds, clip.frame_rate);
  const int windows = (frames - window) / stride + 1;
  const int samples = options.samples_per_window;
  Eigen::MatrixXd out(windows, samples * 2 * width);
  for (int w = 0; w < windows; ++w)
    for (int s = 0; s < samples; ++s) {
      const int f = w * stride + std::min(window - 1, static_cast<int>(std::lround(double(s) * window / samples)));
      out.block(w, s * 2 * width, 1, width) = positions.row(f);
      out.block(w, s * 2 * width + width, 1, width) = velocities.row(f);
    }
  return out;
}

Gaussian FitGaussian(const Eigen::MatrixXd& samples) { return Moments::Of(samples).Fit(); }

double FrechetDistance(const Gaussian& a, const Gaussian& b) {
  // tr(A + B - 2 (A^1/2 B A^1/2)^1/2) is min over rotations Q of |A^1/2 - Q B^1/2|_F^2
  // (orthogonal Procrustes: Q from the SVD of B^1/2 A^1/2). Summing that residual keeps the
  // small differences that subtracting traces of thousands of cm^2 would round away.
  const Eigen::MatrixXd root_a = SymmetricSqrt(a.covariance), root_b = SymmetricSqrt(b.covariance);
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(root_b * root_a, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::MatrixXd rotation = svd.matrixV() * svd.matrixU().transpose();
  return std::sqrt((a.mean - b.mean).squaredNorm() + (root_a - rotation * root_b).squaredNorm());
}

absl::StatusOr<StyleReference> BuildStyleReference(const FeatureLayout& layout,
                                                   const std::vector<const Clip*>& style_clips,
                                                   const std::vector<const Clip*>& neutral_clips,
                                                   const StyleDistanceOptions& options) {
  if (absl::Status s = CheckOptions(options); !s.ok()) return s;
  if (style_clips.size() < 2)
    return absl::InvalidArgumentError(absl::StrCat(
        "the style reference has ", style_clips.size(),
        " clips; it needs at least 2 (each is measured against the others to place 0)"));
  if (neutral_clips.empty()) return absl::InvalidArgumentError("the neutral set is empty (it places 1)");
  auto style = SetFeatures(layout, style_clips, "style reference", options);
  if (!style.ok()) return style.status();
  auto neutral = SetFeatures(layout, neutral_clips, "neutral", options);
  if (!neutral.ok()) return neutral.status();

  // PCA of both sets weighted one half each: their covariances and the axis between them.
  const Gaussian style_fit = PooledFit(*style), neutral_fit = PooledFit(*neutral);
  const Eigen::VectorXd between = style_fit.mean - neutral_fit.mean;
  const Eigen::MatrixXd pooled =
      0.5 * (style_fit.covariance + neutral_fit.covariance) + 0.25 * between * between.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(pooled);  // ascending eigenvalues
  const Eigen::Index dims = pooled.rows();
  const double largest = solver.eigenvalues()(dims - 1);
  Eigen::Index components = 0;
  while (components < std::min<Eigen::Index>(options.components, dims) &&
         solver.eigenvalues()(dims - 1 - components) > 1e-10 * largest)
    ++components;
  if (components == 0) return absl::InvalidArgumentError("the reference and neutral clips do not move");

  StyleReference reference;
  reference.options = options;
  reference.centre = (0.5 * (style_fit.mean + neutral_fit.mean)).transpose();
  reference.basis = solver.eigenvectors().rightCols(components).rowwise().reverse();

  std::vector<Moments> clip_moments;
  Moments total;
  for (const Eigen::MatrixXd& features : *style) {
    clip_moments.push_back(Moments::Of(Project(reference, features)));
    if (clip_moments.size() == 1) total = clip_moments[0];
    else total += clip_moments.back();
  }
  reference.fit = total.Fit();
  reference.num_windows = static_cast<int>(total.count);
  for (const Moments& m : clip_moments)
    reference.real_distances.push_back(FrechetDistance(m.Fit(), (total - m).Fit()));
  for (const Eigen::MatrixXd& features : *neutral)
    reference.neutral_distances.push_back(FrechetDistance(FitGaussian(Project(reference, features)), reference.fit));

  std::vector<double> sorted = reference.real_distances;
  std::sort(sorted.begin(), sorted.end());
  const std::size_t half = sorted.size() / 2;
  reference.real = sorted.size() % 2 == 1 ? sorted[half] : 0.5 * (sorted[half - 1] + sorted[half]);
  for (double d : reference.neutral_distances) reference.neutral += d / reference.neutral_distances.size();
  return reference;
}

absl::StatusOr<double> StyleFrechetDistance(const FeatureLayout& layout, const StyleReference& reference,
                                            const Clip& clip) {
  auto features = PoseWindowFeatures(layout, clip, reference.options);
  if (!features.ok()) return features.status();
  if (features->cols() != reference.centre.cols())
    return absl::InvalidArgumentError("the clip's features do not match the reference's (another skeleton)");
  return FrechetDistance(FitGaussian(Project(reference, *features)), reference.fit);
}

std::optional<double> NormalisedStyleDistance(const StyleReference& reference, double distance) {
  if (!(reference.neutral > reference.real)) return std::nullopt;
  return (distance - reference.real) / (reference.neutral - reference.real);
}

}  // namespace motionstyle
