#include "motionstyle/stylizer.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "absl/strings/str_cat.h"
#include "motionstyle/elastic_patch_matcher.h"
#include "motionstyle/features.h"
#include "motionstyle/gait.h"
#include "motionstyle/latent_statistics.h"
#include "motionstyle/mirror.h"
#include "motionstyle/motion_codec.h"

namespace motionstyle {
namespace {

constexpr int kMirrorMeanStride = 4;

// One style's result on its own output time base.
struct StyledSequence {
  RowMatrixXf latent;           // output frames x latent, coloured with the style
  RowMatrixXf root;             // output frames x 2: height, speed over ground (per frame)
  std::vector<double> to_source;  // source frame of each output frame
  std::vector<double> from_source;  // per source frame: the output frame that shows it
};

// Piecewise-linear lookup in a sequence sampled at integer positions, clamped at both ends.
double Lerp(const std::vector<double>& values, double at) {
  const int last = static_cast<int>(values.size()) - 1;
  if (at <= 0 || last == 0) return values.front();
  if (at >= last) return values.back();
  const int i = static_cast<int>(at);
  const double a = at - i;
  return (1 - a) * values[i] + a * values[i + 1];
}

// For each source frame s, the fractional output frame u with to_source(u) = s. The time map
// is increasing and piecewise linear, so its inverse is too; past its end it continues at the
// last rate.
std::vector<double> InvertTimeMap(const std::vector<double>& to_source, int source_frames) {
  std::vector<double> from(source_frames);
  const int T = static_cast<int>(to_source.size());
  const double last_rate = T > 1 ? to_source[T - 1] - to_source[T - 2] : 1.0;
  int t = 0;
  for (int s = 0; s < source_frames; ++s) {
    while (t + 1 < T && to_source[t + 1] <= s) ++t;
    const double next = t + 1 < T ? to_source[t + 1] : to_source[t] + last_rate;
    from[s] = t + (s - to_source[t]) / (next - to_source[t]);
  }
  return from;
}

// Centred moving average over `window` frames (shorter at the ends).
RowMatrixXf MovingAverage(const RowMatrixXf& x, int window) {
  const int n = static_cast<int>(x.rows());
  RowMatrixXf prefix = RowMatrixXf::Zero(n + 1, x.cols());
  for (int i = 0; i < n; ++i) prefix.row(i + 1) = prefix.row(i) + x.row(i);
  RowMatrixXf out(n, x.cols());
  for (int i = 0; i < n; ++i) {
    const int a = std::max(0, i - window / 2), b = std::min(n, i - window / 2 + window);
    out.row(i) = (prefix.row(b) - prefix.row(a)) / static_cast<float>(b - a);
  }
  return out;
}

// The swapped, seam-blended and coloured latent sequence of one style, with the root values
// of the style frames it used. With a content window (frames, 0 for none) its slow component
// is replaced by the style's mean: the source's slow component takes its place later.
StyledSequence SwapPatches(const StyleBank& bank, const PatchPlan& plan, int source_frames, int content_window) {
  const int L = bank.patch_frames;
  const int T = static_cast<int>(plan.time_map.source_frame.size());
  const int seams = static_cast<int>(plan.seams.size());
  RowMatrixXf swapped(T, bank.whitened.cols());
  StyledSequence out;
  out.root.resize(T, 2);
  for (int t = 0; t < T; ++t) {
    const int k = t / L, i = t % L;
    const int main_frame = bank.patch_start[plan.patches[k].bank_patch] + i;
    const int seam = (t - L / 2) / L;
    const bool has_seam = t >= L / 2 && seam < seams;
    const double w = has_seam ? SeamWeight(i, L) : 1.0;
    swapped.row(t) = bank.whitened.row(main_frame);
    out.root(t, 0) = bank.height[main_frame];
    out.root(t, 1) = bank.speed[main_frame];
    if (has_seam) {
      const int seam_frame = bank.patch_start[plan.seams[seam].bank_patch] + (t - L / 2 - seam * L);
      swapped.row(t) = w * swapped.row(t) + (1 - w) * bank.whitened.row(seam_frame);
      out.root(t, 0) = w * out.root(t, 0) + (1 - w) * bank.height[seam_frame];
      out.root(t, 1) = w * out.root(t, 1) + (1 - w) * bank.speed[seam_frame];
    }
  }
  out.latent = Colour(bank.statistics, swapped);
  if (content_window > 0) {
    out.latent -= MovingAverage(out.latent, content_window);
    out.latent.rowwise() += bank.statistics.mean;
  }
  out.to_source = plan.time_map.source_frame;
  out.from_source = InvertTimeMap(out.to_source, source_frames);
  return out;
}

// Gaussian filter along time (edges clamped).
RowMatrixXf GaussianSmooth(const RowMatrixXf& x, double sigma) {
  const int n = static_cast<int>(x.rows());
  const int radius = static_cast<int>(std::ceil(3 * sigma));
  std::vector<float> kernel(2 * radius + 1);
  float total = 0;
  for (int k = -radius; k <= radius; ++k) total += kernel[k + radius] = static_cast<float>(std::exp(-0.5 * k * k / (sigma * sigma)));
  RowMatrixXf out = RowMatrixXf::Zero(n, x.cols());
  for (int i = 0; i < n; ++i)
    for (int k = -radius; k <= radius; ++k) out.row(i) += (kernel[k + radius] / total) * x.row(std::clamp(i + k, 0, n - 1));
  return out;
}

// The source's root path on the ground (positions and unwrapped heading per source frame).
struct RootPath {
  std::vector<double> x, z, heading, distance;  // distance: travelled along the path
};
RootPath SourcePath(const Features& f) {
  RootPath path;
  double x = f.start_position.x(), z = f.start_position.z(), heading = f.start_heading, distance = 0;
  for (int i = 0; i < f.num_frames(); ++i) {
    path.x.push_back(x);
    path.z.push_back(z);
    path.heading.push_back(heading);
    path.distance.push_back(distance);
    const double fwd = f.trajectory(i, kForwardVelocity), left = f.trajectory(i, kLeftVelocity);
    x += std::cos(heading) * left + std::sin(heading) * fwd;
    z += -std::sin(heading) * left + std::cos(heading) * fwd;
    heading += f.trajectory(i, kHeadingChange);
    distance += std::hypot(fwd, left);
  }
  return path;
}

// Source frame at which the path has travelled `d` (the first such frame when it stands).
double FrameAtDistance(const std::vector<double>& distance, double d) {
  const auto it = std::lower_bound(distance.begin(), distance.end(), d);
  if (it == distance.begin()) return 0;
  if (it == distance.end()) return distance.size() - 1.0;
  const int i = static_cast<int>(it - distance.begin());
  const double span = distance[i] - distance[i - 1];
  return span > 0 ? i - 1 + (d - distance[i - 1]) / span : i;
}

// Trajectory channels of a root that is at (x, z, heading) per output frame.
void FillTrajectory(const std::vector<double>& x, const std::vector<double>& z, const std::vector<double>& heading,
                    Features* out) {
  const int T = static_cast<int>(x.size());
  for (int t = 0; t + 1 < T; ++t) {
    const double dx = x[t + 1] - x[t], dz = z[t + 1] - z[t];
    const double c = std::cos(heading[t]), s = std::sin(heading[t]);
    out->trajectory(t, kForwardVelocity) = s * dx + c * dz;
    out->trajectory(t, kLeftVelocity) = c * dx - s * dz;
    out->trajectory(t, kHeadingChange) = heading[t + 1] - heading[t];
  }
  out->start_position = Vec3(x[0], 0, z[0]);
  out->start_heading = heading[0];
}

}  // namespace

absl::Status CheckStylizeRequest(const Model& model, const std::vector<WeightedStyle>& styles,
                                 const StylizeOptions& options) {
  auto invalid = [](auto&&... parts) { return absl::InvalidArgumentError(absl::StrCat(parts...)); };
  if (styles.empty()) return invalid("no style given");
  if (options.elastic && !(options.stretch_range > 0 && options.stretch_range < 1))
    return invalid("stretch range must be in (0, 1), got ", options.stretch_range);
  if (options.elastic && !(options.stretch_step_seconds > 0))
    return invalid("stretch step must be positive, got ", options.stretch_step_seconds, " s");
  if (!(options.tempo_weight >= 0)) return invalid("tempo weight must be >= 0, got ", options.tempo_weight);
  if (options.keep_content && !(options.content_window_seconds > 0))
    return invalid("content window must be positive, got ", options.content_window_seconds, " s");
  if (!(options.smoothing_frames >= 0 && options.smoothing_frames <= 10))
    return invalid("smoothing must be in [0, 10] frames, got ", options.smoothing_frames);
  if (std::string e = options.strength.Check(); !e.empty()) return invalid("strength: ", e);
  if (options.strength.Min() < 0 || options.strength.Max() > 1)
    return invalid("strength must stay in [0, 1], got values from ", options.strength.Min(), " to ",
                   options.strength.Max());
  for (std::size_t i = 0; i < styles.size(); ++i) {
    const WeightedStyle& s = styles[i];
    if (s.bank == nullptr) return invalid("style ", i, " has no bank");
    if (s.bank->model_id != model.id)
      return invalid("style ", i, " was prepared with model ", s.bank->model_id, ", not this model (", model.id, ")");
    if (s.bank->patch_frames < MinimumPatchFrames(model))
      return invalid("style ", i, ": patch of ", s.bank->patch_frames, " frames is shorter than the minimum ",
                     MinimumPatchFrames(model));
    if (std::string e = s.weight.Check(); !e.empty()) return invalid("style ", i, " weight: ", e);
    if (s.weight.Min() < 0) return invalid("style ", i, " has a negative weight (", s.weight.Min(), ")");
  }
  return absl::OkStatus();
}

absl::StatusOr<StylizedClip> Stylize(const Model& model, const Clip& source, const std::vector<WeightedStyle>& styles,
                                     const StylizeOptions& options) {
  if (auto s = CheckStylizeRequest(model, styles, options); !s.ok()) return s;
  if (source.num_frames == 0) return absl::InvalidArgumentError("source has no frames");
  const FeatureLayout& layout = model.layout;
  const double fps = layout.frame_rate;
  std::optional<Clip> resampled;
  if (!SameFrameRate(source.frame_rate, fps)) resampled = Resample(source, fps);
  const Clip& clip = resampled ? *resampled : source;
  auto features = ToFeatures(layout, clip);
  if (!features.ok()) return absl::InvalidArgumentError(absl::StrCat("source: ", features.status().message()));
  const int N = features->num_frames();
  const RowMatrixXf source_latent = EncodeFeatures(model, *features);
  const LatentStatistics source_statistics = FitLatentStatistics({&source_latent});
  const RowMatrixXf whitened = Whiten(source_statistics, source_latent);
  const double source_cadence = options.elastic && options.tempo_weight > 0 ? Cadence(layout, clip) : 0;

  const int content_window = options.keep_content ? FramesIn(options.content_window_seconds, fps) : 0;

  // Each style on its own time base.
  const int n_styles = static_cast<int>(styles.size());
  std::vector<StyledSequence> styled(n_styles);
#pragma omp parallel for schedule(dynamic) if (n_styles > 1)
  for (int i = 0; i < n_styles; ++i) {
    const StyleBank& bank = *styles[i].bank;
    const int L = bank.patch_frames;
    ElasticSearch search;
    search.lengths = ConverterLengths(L, options.elastic, options.stretch_range, options.stretch_step_seconds, fps);
    if (options.elastic) {
      search.target_length = TempoTargetLength(L, search.lengths, bank.cadence, source_cadence);
      if (search.target_length > 0) search.tempo_weight = options.tempo_weight;
    }
    styled[i] = SwapPatches(bank, MatchElasticPatches(whitened, bank, search), N, content_window);
  }

  // Strength and weights per source frame (at the middle of each step for the rate).
  auto strength_at = [&](double s) { return options.strength.At(s / fps); };
  auto weights_at = [&](double s) {
    std::vector<double> w(n_styles);
    double total = 0;
    for (int i = 0; i < n_styles; ++i) total += w[i] = styles[i].weight.At(s / fps);
    for (double& v : w) v = total > 0 ? v / total : 1.0 / n_styles;
    return w;
  };
  // Output frame of every source frame: the integral of the mixed playback rate.
  std::vector<double> output_at(N, 0.0);
  for (int s = 0; s + 1 < N; ++s) {
    const double a = strength_at(s + 0.5);
    const std::vector<double> w = weights_at(s + 0.5);
    double styled_rate = 0;
    for (int i = 0; i < n_styles; ++i) styled_rate += w[i] * (styled[i].from_source[s + 1] - styled[i].from_source[s]);
    output_at[s + 1] = output_at[s] + (1 - a) + a * styled_rate;
  }
  const int T = static_cast<int>(std::floor(output_at[N - 1] + 1e-6)) + 1;
  std::vector<double> source_at(T);  // the inverse: source frame of each output frame
  for (int t = 0, s = 0; t < T; ++t) {
    while (s + 2 < N && output_at[s + 1] <= t) ++s;
    const double span = s + 1 < N ? output_at[s + 1] - output_at[s] : 1;
    source_at[t] = std::min(static_cast<double>(N - 1), s + (span > 0 ? (t - output_at[s]) / span : 0));
  }

  // Slow source component for keep_content, per source frame.
  RowMatrixXf slow;
  if (options.keep_content) {
    auto mirrored = ToFeatures(layout, MirrorClip(MakeMirror(layout), layout, clip));
    if (!mirrored.ok()) return mirrored.status();
    // The mirror's mean from every 4th frame: a quarter of an encode, within rounding of the
    // full mean for anything longer than a step.
    const Eigen::RowVectorXf mirrored_mean =
        MeanLatent(model.weights, model.normalisation.Apply(mirrored->pose), kMirrorMeanStride);
    const Eigen::RowVectorXf symmetric_mean = 0.5f * (source_latent.colwise().mean() + mirrored_mean);
    slow = MovingAverage(source_latent, content_window);
    slow.rowwise() -= symmetric_mean;
  }

  // Mix in source time.
  const RowMatrixXf source_root = features->trajectory.rightCols<1>().cast<float>();  // height
  RowMatrixXf latent(T, source_latent.cols());
  std::vector<double> height(T), style_speed(T), strength(T);
  for (int t = 0; t < T; ++t) {
    const double s = source_at[t];
    const double a = strength_at(s);
    const std::vector<double> w = weights_at(s);
    Eigen::RowVectorXf mixed = options.keep_content ? SampleRows(slow, &s, 1).row(0).eval()
                                                    : Eigen::RowVectorXf::Zero(latent.cols());
    double h = 0, v = 0;
    for (int i = 0; i < n_styles; ++i) {
      const double u = Lerp(styled[i].from_source, s);
      mixed += static_cast<float>(w[i]) * SampleRows(styled[i].latent, &u, 1).row(0);
      const Eigen::RowVectorXf root = SampleRows(styled[i].root, &u, 1).row(0);
      h += w[i] * root(0);
      v += w[i] * root(1);
    }
    latent.row(t) = static_cast<float>(1 - a) * SampleRows(source_latent, &s, 1).row(0) + static_cast<float>(a) * mixed;
    height[t] = (1 - a) * SampleRows(source_root, &s, 1)(0, 0) + a * h;
    style_speed[t] = v;
    strength[t] = a;
  }

  // Decode; smooth in proportion to the strength so strength 0 stays the reconstruction.
  Features out;
  out.pose = model.normalisation.Undo(Decode(model.weights, latent));
  if (options.smoothing_frames > 0) {
    const RowMatrixXf smooth = GaussianSmooth(out.pose, options.smoothing_frames);
    for (int t = 0; t < T; ++t)
      out.pose.row(t) = static_cast<float>(1 - strength[t]) * out.pose.row(t) + static_cast<float>(strength[t]) * smooth.row(t);
  }
  out.trajectory.setZero(T, kTrajectoryChannels);
  for (int t = 0; t < T; ++t) out.trajectory(t, kHeight) = height[t];

  // Root.
  const RootPath path = SourcePath(*features);
  std::vector<double> root_frame(source_at);  // where on the source path each output frame is
  if (options.root == RootMode::kStyleStride) {
    double travelled = 0;
    for (int t = 0; t < T; ++t) {
      root_frame[t] = FrameAtDistance(path.distance, travelled);
      const double source_step = t + 1 < T ? Lerp(path.distance, source_at[t + 1]) - Lerp(path.distance, source_at[t]) : 0;
      travelled += (1 - strength[t]) * source_step + strength[t] * style_speed[t];
    }
  }
  std::vector<double> x(T), z(T), heading(T);
  for (int t = 0; t < T; ++t) {
    x[t] = Lerp(path.x, root_frame[t]);
    z[t] = Lerp(path.z, root_frame[t]);
    heading[t] = Lerp(path.heading, root_frame[t]);
  }
  FillTrajectory(x, z, heading, &out);

  StylizedClip result;
  result.clip = ClipLike(model, out, source);
  result.mean_stretch = N > 1 ? (T - 1.0) / (N - 1.0) : 1.0;
  const double to_model_frames = fps / source.frame_rate;
  std::vector<double> output_strength;
  for (int j = 0; j < result.clip.num_frames; ++j) {
    result.source_time.push_back(Lerp(source_at, j * to_model_frames) / fps);
    output_strength.push_back(Lerp(strength, j * to_model_frames));
  }
  if (options.clean_up_feet) result.clip = CleanUpFootContacts(layout, result.clip, options.feet, output_strength);
  return result;
}

}  // namespace motionstyle
