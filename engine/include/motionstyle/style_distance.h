// How far a clip's manner is from real clips of a style: a measure that knows nothing of the
// converter, so it can judge any converter (offline, streamed, another method) on one scale.
//
// Features: windows of 1 s of joint positions and velocities, root-relative (each frame's
// joints minus its pelvis, turned into the pelvis' heading frame, so where the character
// walks and which way it faces do not count, and turns barely do), sampled 6 times per
// window, one window every 0.1 s. No latent of the model enters: the model's own features
// would reward whatever its decoder makes easily, and would judge the converter with itself.
// Horizontal root motion is left out on purpose: the converter keeps the source's path by
// design (METHOD.md), so a speed difference would be a distance no stylised output could
// ever close.
//
// Distance: the windows are reduced by PCA (12 components) fitted on the reference clips'
// windows and the neutral clips' windows, each set weighted one half, so the axis from
// neutral to style is always among the components whatever the style's own spread; then the
// Fréchet distance (2-Wasserstein) between Gaussian fits of the clip's windows and of every
// reference window. Normalised, 0 is where a real clip of the style lies (the median
// distance of each reference clip to the others, leave-one-out) and 1 where the neutral
// clips lie (their mean distance), so single clips are compared with single clips and the
// bias of fitting a Gaussian to a few seconds cancels.
//
// Limits: at least 2 s of motion per clip (MinimumStyleFrames); two reference clips and one
// neutral clip at the least, more make 0 and 1 steadier (with 20-odd real walks of a style,
// held-out real walks lie at 0.06 on average, most within +-0.2, the most varied style's up to
// 1.2; cut to 2 s, at 0.34: bench/RESULTS.md). Differences in directions neither reference
// nor neutral clips vary in (decoder jitter, for example) are not seen: the quality report's
// jerk measures those.
#pragma once

#include <optional>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "motionstyle/clip.h"
#include "motionstyle/feature_layout.h"

namespace motionstyle {

struct StyleDistanceOptions {
  double window_seconds = 1.0;       // one window: about one gait cycle of a walk
  int samples_per_window = 6;        // frames read in each window, evenly spaced
  double window_step_seconds = 0.1;  // from one window's start to the next
  // Velocities enter the features as the displacement over this time, so that a limb's
  // swing weighs about as much in its velocities as in its positions.
  double velocity_seconds = 0.1;
  int components = 12;               // PCA size (fewer when the sets span fewer)
  // The joints measured (a body part's: the lower body's style apart from the arms'); empty:
  // every rotating joint below the pelvis. Joints that do not rotate and the pelvis are
  // left out either way.
  std::vector<int> joints;
};

// Frames a clip at `frame_rate` needs to be measured: two windows' length (2 s by default,
// eleven windows), below which a Gaussian fit says more about the phase of the gait it
// happens to cover than about its manner.
int MinimumStyleFrames(double frame_rate, const StyleDistanceOptions& options = {});

// One row per window of `clip` (on `layout`'s skeleton; any frame rate, windows are measured
// in seconds), each the concatenation, over the window's samples, of every joint below the
// trajectory joint's root-relative position and velocity in the heading frame (cm and cm per
// velocity_seconds for the bundled data): samples_per_window * 6 * (joints below the pelvis,
// or options.joints) columns. INVALID_ARGUMENT when the skeleton is not the layout's, the clip is shorter than
// MinimumStyleFrames, or the options are not positive.
absl::StatusOr<Eigen::MatrixXd> PoseWindowFeatures(const FeatureLayout& layout, const Clip& clip,
                                                   const StyleDistanceOptions& options = {});

// A Gaussian fit: the mean and the (maximum-likelihood, divided by n) covariance of samples.
struct Gaussian {
  Eigen::VectorXd mean;
  Eigen::MatrixXd covariance;
};

// The fit of `samples` (one sample per row, at least one row).
Gaussian FitGaussian(const Eigen::MatrixXd& samples);

// The Fréchet (2-Wasserstein) distance between two Gaussians of one dimension:
// sqrt(|ma - mb|^2 + tr(A + B - 2 (A^1/2 B A^1/2)^1/2)), the square roots from symmetric
// eigendecompositions (negative rounding clamped to 0), the trace as the equal Procrustes
// residual min over rotations Q of |A^1/2 - Q B^1/2|^2, so equal fits give 0 to rounding
// rather than the difference of two large traces. A metric: 0 for equal fits, |ma - mb| for
// equal covariances, symmetric. (FID reports its square.)
double FrechetDistance(const Gaussian& a, const Gaussian& b);

// The real clips of one style, prepared once, and the neutral clips that place 1.
struct StyleReference {
  StyleDistanceOptions options;
  Eigen::RowVectorXd centre;  // of the features, the two sets weighted one half each
  Eigen::MatrixXd basis;      // features x components, orthonormal PCA directions
  Gaussian fit;               // every reference window, in components
  int num_windows = 0;        // reference windows
  std::vector<double> real_distances;     // each reference clip to the others (leave-one-out)
  std::vector<double> neutral_distances;  // each neutral clip to the reference
  double real = 0;     // median of real_distances: where 0 is
  double neutral = 0;  // mean of neutral_distances: where 1 is
};

// The reference from `style_clips` (real clips of the style, at least 2) and `neutral_clips`
// (at least 1: the unstylised motion, e.g. the converter's source), every clip on `layout`'s
// skeleton and at least MinimumStyleFrames long. INVALID_ARGUMENT naming the set and the
// clip's index otherwise. The PCA sees the left-out clip of each leave-one-out distance (one
// fit for all); the Gaussian does not.
absl::StatusOr<StyleReference> BuildStyleReference(const FeatureLayout& layout,
                                                   const std::vector<const Clip*>& style_clips,
                                                   const std::vector<const Clip*>& neutral_clips,
                                                   const StyleDistanceOptions& options = {});

// The Fréchet distance of `clip`'s windows to the reference's, in its components (the raw
// value, before normalisation). PoseWindowFeatures' errors.
absl::StatusOr<double> StyleFrechetDistance(const FeatureLayout& layout, const StyleReference& reference,
                                            const Clip& clip);

// (distance - real) / (neutral - real): 0 at a real clip of the style, 1 at the neutral
// clips; below 0 is closer than a typical real clip, above 1 farther than the neutral clips.
// None when the neutral clips are no farther from the reference than its own clips are
// (neutral <= real: the style does not differ from the neutral motion by this measure).
std::optional<double> NormalisedStyleDistance(const StyleReference& reference, double distance);

}  // namespace motionstyle
