#include "motionstyle/trainer.h"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "motionstyle/metrics.h"
#include "motionstyle/motion_codec.h"

namespace motionstyle {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) { return std::chrono::duration<double>(Clock::now() - since).count(); }

// The four tensors as flat arrays, for the optimiser.
std::vector<Eigen::Map<Eigen::ArrayXf>> Flat(AutoencoderWeights& w) {
  return {Eigen::Map<Eigen::ArrayXf>(w.w1.data(), w.w1.size()), Eigen::Map<Eigen::ArrayXf>(w.b1.data(), w.b1.size()),
          Eigen::Map<Eigen::ArrayXf>(w.w2.data(), w.w2.size()), Eigen::Map<Eigen::ArrayXf>(w.b2.data(), w.b2.size())};
}
const char* const kTensorNames[] = {"w1", "b1", "w2", "b2"};

// Adam (Kingma and Ba) with bias correction.
struct Adam {
  AutoencoderWeights m, v;
  long step = 0;

  explicit Adam(const AutoencoderShape& shape) : m(AutoencoderWeights::Zeros(shape)), v(AutoencoderWeights::Zeros(shape)) {}

  void Update(AutoencoderWeights* weights, AutoencoderWeights& grad, float lr) {
    constexpr float kBeta1 = 0.9f, kBeta2 = 0.999f, kEpsilon = 1e-8f;
    ++step;
    const float c1 = 1 - std::pow(kBeta1, static_cast<float>(step));
    const float c2 = 1 - std::pow(kBeta2, static_cast<float>(step));
    auto w = Flat(*weights), g = Flat(grad), mm = Flat(m), vv = Flat(v);
    for (std::size_t i = 0; i < w.size(); ++i) {
      mm[i] = kBeta1 * mm[i] + (1 - kBeta1) * g[i];
      vv[i] = kBeta2 * vv[i] + (1 - kBeta2) * g[i].square();
      w[i] -= lr * (mm[i] / c1) / ((vv[i] / c2).sqrt() + kEpsilon);
    }
  }
};

float LearningRate(const TrainOptions& o, long step, long total) {
  constexpr long kWarmup = 200;
  if (step < kWarmup) return o.learning_rate * static_cast<float>(step + 1) / kWarmup;
  const double progress = std::min(1.0, static_cast<double>(step - kWarmup) / std::max(1L, total - kWarmup));
  return o.learning_rate * static_cast<float>(0.05 + 0.95 * 0.5 * (1 + std::cos(M_PI * progress)));
}

// Draws training windows: a clip with probability proportional to its length, then a start
// uniformly within it, so every frame of data is about equally likely to be trained on.
class WindowSampler {
 public:
  WindowSampler(const std::vector<RowMatrixXf>& clips, int window) : clips_(clips), window_(window) {
    for (const auto& c : clips) lengths_.push_back(static_cast<double>(c.rows()));
    pick_clip_ = std::discrete_distribution<std::size_t>(lengths_.begin(), lengths_.end());
  }

  // Fills `out` with one batch (copies: windows of a clip are cheap to copy).
  void Sample(std::mt19937_64& rng, int batch, std::vector<RowMatrixXf>* out) {
    out->resize(batch);
    for (int b = 0; b < batch; ++b) {
      const RowMatrixXf& clip = clips_[pick_clip_(rng)];
      const long length = std::min<long>(window_, clip.rows());
      const long start = std::uniform_int_distribution<long>(0, clip.rows() - length)(rng);
      (*out)[b] = clip.middleRows(start, length);
    }
  }

 private:
  const std::vector<RowMatrixXf>& clips_;
  int window_;
  std::vector<double> lengths_;
  std::discrete_distribution<std::size_t> pick_clip_;
};

// A hash of the training set, stored in checkpoints so a resume uses the same data.
std::string DataFingerprint(const TrainingData& data) {
  std::uint64_t h = 1469598103934665603ull;
  auto mix = [&](std::uint64_t v) { h = (h ^ v) * 1099511628211ull; };
  for (const auto& m : data.train) {
    mix(static_cast<std::uint64_t>(m.rows()));
    float first = m.size() ? m(0, 0) : 0.f;
    std::uint32_t bits;
    std::memcpy(&bits, &first, 4);
    mix(bits);
  }
  return absl::StrFormat("%016x", h);
}

void SaveCheckpoint(const std::string& path, const Model& model, const Adam& adam, long total_steps,
                    const std::mt19937_64& rng, const std::string& fingerprint) {
  TensorFile file = ModelToTensorFile(model);
  auto add = [&](const std::string& prefix, AutoencoderWeights w) {
    auto flat = Flat(w);
    for (std::size_t i = 0; i < flat.size(); ++i) {
      Tensor t;
      t.dtype = DType::kF32;
      t.shape = {static_cast<std::int64_t>(flat[i].size())};
      t.values.assign(flat[i].data(), flat[i].data() + flat[i].size());
      file.tensors[prefix + kTensorNames[i]] = std::move(t);
    }
  };
  add("adam.m.", adam.m);
  add("adam.v.", adam.v);
  std::ostringstream rng_state;
  rng_state << rng;
  file.metadata["training.step"] = std::to_string(adam.step);
  file.metadata["training.total_steps"] = std::to_string(total_steps);
  file.metadata["training.rng"] = rng_state.str();
  file.metadata["training.data"] = fingerprint;
  if (auto s = WriteTensorFile(file, path); !s.ok()) std::fprintf(stderr, "warning: checkpoint not written: %s\n", s.ToString().c_str());
}

absl::Status LoadCheckpoint(const std::string& path, const std::string& fingerprint, Model* model, Adam* adam,
                            long* total_steps, std::mt19937_64* rng) {
  auto file = ReadTensorFile(path);
  if (!file.ok()) return file.status();
  auto loaded = ModelFromTensorFile(*file, path);
  if (!loaded.ok()) return loaded.status();
  const AutoencoderShape want = model->weights.shape(), got = loaded->weights.shape();
  if (want.pose_dim != got.pose_dim || want.hidden != got.hidden || want.latent != got.latent || want.kernel != got.kernel)
    return absl::InvalidArgumentError(absl::StrCat(path, ": checkpoint architecture differs from the requested one"));
  for (const char* key : {"training.step", "training.total_steps", "training.rng", "training.data"})
    if (!file->metadata.count(key)) return absl::InvalidArgumentError(absl::StrCat(path, ": not a checkpoint (no ", key, ")"));
  if (file->metadata["training.data"] != fingerprint)
    return absl::InvalidArgumentError(absl::StrCat(path, ": checkpoint was made on other training data"));
  model->weights = loaded->weights;
  for (auto [prefix, target] : {std::pair{"adam.m.", &adam->m}, std::pair{"adam.v.", &adam->v}}) {
    auto flat = Flat(*target);
    for (std::size_t i = 0; i < flat.size(); ++i) {
      auto it = file->tensors.find(std::string(prefix) + kTensorNames[i]);
      if (it == file->tensors.end() || static_cast<Eigen::Index>(it->second.values.size()) != flat[i].size())
        return absl::InvalidArgumentError(absl::StrCat(path, ": optimiser state ", prefix, kTensorNames[i], " missing or wrong size"));
      for (Eigen::Index k = 0; k < flat[i].size(); ++k) flat[i][k] = static_cast<float>(it->second.values[k]);
    }
  }
  adam->step = std::stol(file->metadata["training.step"]);
  *total_steps = std::stol(file->metadata["training.total_steps"]);
  std::istringstream(file->metadata["training.rng"]) >> *rng;
  return absl::OkStatus();
}

// One line of progress: a bar on a terminal, plain lines in a log.
class ProgressLine {
 public:
  explicit ProgressLine(std::ostream* out) : out_(out), tty_(isatty(STDERR_FILENO)) {}

  void Show(long step, long total, float loss, double val_mse, double val_cm, double frames_per_s, double eta_s,
            bool force) {
    if (out_ == nullptr) return;
    if (!force && Seconds(last_) < (tty_ ? 0.25 : 10)) return;
    last_ = Clock::now();
    const int width = 30;
    const int filled = static_cast<int>(width * static_cast<double>(step) / std::max(1L, total));
    std::string bar = std::string(filled, '#') + std::string(width - filled, '.');
    // Before the first validation there is no value to show (not "nan").
    const std::string val = std::isnan(val_mse) ? "val -" : absl::StrFormat("val %.4f (%.2f cm)", val_mse, val_cm);
    const std::string line = absl::StrFormat("[%s] %3d%% step %ld/%ld loss %.4f %s %.0fk frames/s ETA %d:%02d", bar,
                                             static_cast<int>(100.0 * step / std::max(1L, total)), step, total, loss,
                                             val, frames_per_s / 1000, static_cast<int>(eta_s) / 60,
                                             static_cast<int>(eta_s) % 60);
    *out_ << (tty_ ? "\r" : "") << line << (tty_ ? "" : "\n") << std::flush;
  }
  void Finish() {
    if (out_ != nullptr && tty_) *out_ << "\n";
  }
  void Message(const std::string& text) {
    if (out_ != nullptr) *out_ << (tty_ ? "\r" : "") << text << "\n" << std::flush;
  }

 private:
  std::ostream* out_;
  bool tty_;
  Clock::time_point last_ = Clock::now() - std::chrono::hours(1);
};

}  // namespace

std::pair<double, double> ValidationError(const Model& model, const TrainingData& data) {
  const std::size_t n = data.validation.size();
  std::vector<double> mse(n), cm(n), elements(n), frames(n);
#pragma omp parallel for schedule(dynamic)
  for (std::size_t i = 0; i < n; ++i) {
    const RowMatrixXf decoded = Decode(model.weights, Encode(model.weights, data.validation[i]));
    mse[i] = (decoded - data.validation[i]).squaredNorm();
    elements[i] = static_cast<double>(decoded.size());
    Features f = data.validation_features[i];
    f.pose = model.normalisation.Undo(decoded);
    cm[i] = MeanJointPositionError(model.layout, data.validation_clips[i], ClipLike(model, f, data.validation_clips[i]));
    frames[i] = decoded.rows();
  }
  double mse_sum = 0, element_sum = 0, cm_sum = 0, frame_sum = 0;
  for (std::size_t i = 0; i < n; ++i) {
    mse_sum += mse[i];
    element_sum += elements[i];
    cm_sum += cm[i] * frames[i];  // frame-weighted: every validation frame counts once
    frame_sum += frames[i];
  }
  return {mse_sum / std::max(1.0, element_sum), cm_sum / std::max(1.0, frame_sum)};
}

absl::StatusOr<TrainResult> Train(const TrainingData& data, const TrainOptions& options) {
  if (data.train.empty()) return absl::InvalidArgumentError("no training data");
  if (options.batch_size < 1 || options.window < options.shape.kernel)
    return absl::InvalidArgumentError(absl::StrCat("batch size must be >= 1 and the window (", options.window,
                                                   ") at least the kernel (", options.shape.kernel, ")"));
  AutoencoderShape shape = options.shape;
  shape.pose_dim = data.layout.pose_dim();
  Model model;
  model.layout = data.layout;
  model.normalisation = data.normalisation;
  model.weights = AutoencoderWeights::Random(shape, options.seed);
  model.provenance = options.provenance;
  Adam adam(shape);
  std::mt19937_64 rng(options.seed);
  const std::string fingerprint = DataFingerprint(data);
  const long steps_per_epoch =
      std::max(1L, static_cast<long>(std::ceil(static_cast<double>(data.train_frames) / (options.batch_size * options.window))));
  long total = options.steps > 0 ? options.steps
               : options.epochs > 0 ? static_cast<long>(std::ceil(options.epochs * steps_per_epoch))
                                    : 0;  // from minutes, after timing the first steps
  ProgressLine progress(options.progress);
  if (!options.resume_from.empty()) {
    if (auto s = LoadCheckpoint(options.resume_from, fingerprint, &model, &adam, &total, &rng); !s.ok()) return s;
    progress.Message(absl::StrCat("resuming at step ", adam.step, " of ", total));
  }
  if (total == 0 && options.minutes <= 0) return absl::InvalidArgumentError("give steps, epochs or minutes");

  WindowSampler sampler(data.train, options.window);
  std::vector<RowMatrixXf> batch;
  std::vector<const RowMatrixXf*> batch_pointers;
  AutoencoderWeights grad = AutoencoderWeights::Zeros(shape);
  const auto start = Clock::now();
  auto last_checkpoint = Clock::now(), last_validation = Clock::now();
  const long first_step = adam.step;
  double frames_done = 0, val_mse = NAN, val_cm = NAN;
  float smoothed_loss = NAN;
  constexpr long kTimingSteps = 30;
  auto finished = [&] {
    return (total > 0 && adam.step >= total) || (options.stop_after > 0 && adam.step - first_step >= options.stop_after);
  };
  while (!finished()) {
    sampler.Sample(rng, options.batch_size, &batch);
    batch_pointers.clear();
    for (const auto& w : batch) {
      batch_pointers.push_back(&w);
      frames_done += static_cast<double>(w.rows());
    }
    const float loss = ReconstructionLossAndGradient(model.weights, batch_pointers, &grad);
    if (!std::isfinite(loss)) {
      progress.Finish();
      return absl::FailedPreconditionError(absl::StrCat(
          "training diverged: the loss is ", loss, " at step ", adam.step + 1, " (learning rate ",
          LearningRate(options, adam.step, std::max(total, adam.step + 1)), "); ",
          options.checkpoint_path.empty() ? "no checkpoint was kept" : "the last good checkpoint is " + options.checkpoint_path,
          "; try a lower --learning-rate"));
    }
    adam.Update(&model.weights, grad, LearningRate(options, adam.step, total == 0 ? kTimingSteps * 100 : total));
    smoothed_loss = std::isnan(smoothed_loss) ? loss : 0.98f * smoothed_loss + 0.02f * loss;
    const double elapsed = Seconds(start);
    if (total == 0 && adam.step - first_step == kTimingSteps) {
      total = first_step + std::max(kTimingSteps, static_cast<long>(options.minutes * 60 / (elapsed / kTimingSteps)));
      progress.Message(absl::StrCat("training for ", total, " steps (about ", options.minutes,
                                    " minutes here; --steps ", total, " repeats this run exactly)"));
    }
    const bool last = finished();
    if (last || Seconds(last_validation) >= options.validate_seconds) {
      std::tie(val_mse, val_cm) = ValidationError(model, data);
      last_validation = Clock::now();
    }
    if (!options.checkpoint_path.empty() && (last || Seconds(last_checkpoint) >= options.checkpoint_seconds)) {
      SaveCheckpoint(options.checkpoint_path, model, adam, total, rng, fingerprint);
      last_checkpoint = Clock::now();
    }
    const double rate = frames_done / std::max(elapsed, 1e-9);
    const long done = adam.step - first_step;
    const double eta = total > 0 && done > 0 ? elapsed / done * (total - adam.step) : 0;
    if (total > 0) progress.Show(adam.step, total, smoothed_loss, val_mse, val_cm, rate, eta, last);
  }
  progress.Finish();
  TrainResult result;
  result.steps = adam.step;
  result.seconds = Seconds(start);
  result.validation_mse = val_mse;
  result.validation_cm = val_cm;
  result.model = std::move(model);
  return result;
}

}  // namespace motionstyle
