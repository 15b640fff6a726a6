#include "motionstyle/style_bank.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include <omp.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "motionstyle/features.h"
#include "motionstyle/fnv1a.h"
#include "motionstyle/gait.h"
#include "motionstyle/mirror.h"
#include "motionstyle/motion_codec.h"
#include "row_product.h"

namespace motionstyle {
namespace {

constexpr char kFormat[] = "motionstyle-style-bank";
constexpr int kVersion = 1;

// Every window of L frames inside each of the two halves of `whitened`, and its length.
void BuildPatches(StyleBank* bank) {
  const int L = bank->patch_frames;
  const int latent = static_cast<int>(bank->whitened.cols());
  bank->patch_start.clear();
  for (int half = 0; half < 2; ++half)
    for (int start = 0; start + L <= bank->clip_frames; ++start) bank->patch_start.push_back(half * bank->clip_frames + start);
  bank->patch_norm.resize(bank->patch_start.size());
  for (int p = 0; p < bank->num_patches(); ++p) {
    // Rows of a row-major matrix are contiguous, so a window is one flat run of values.
    bank->patch_norm[p] = Eigen::Map<const Eigen::RowVectorXf>(bank->whitened.row(bank->patch_start[p]).data(),
                                                               static_cast<Eigen::Index>(L) * latent)
                              .norm();
  }
  // A copy cut into other patches (WithPatchFrames) shares its original's.
  if (!bank->has_search_weights())
    bank->search_weights = std::make_shared<const row_product::PreparedWeights>(bank->whitened.transpose());
}

std::vector<double> Values(const Eigen::Ref<const Eigen::MatrixXf>& m) {
  std::vector<double> out;
  out.reserve(m.size());
  for (Eigen::Index r = 0; r < m.rows(); ++r)
    for (Eigen::Index c = 0; c < m.cols(); ++c) out.push_back(m(r, c));
  return out;
}

Tensor F32(std::vector<std::int64_t> shape, std::vector<double> values) {
  Tensor t;
  t.dtype = DType::kF32;
  t.shape = std::move(shape);
  t.values = std::move(values);
  return t;
}

}  // namespace

int DefaultPatchFrames(double frame_rate) { return std::max(1, static_cast<int>(std::lround(16 * frame_rate / 30))); }

int MinimumPatchFrames(const Model& model) { return (model.weights.kernel + 1) / 2; }

bool StyleBank::has_search_weights() const {
  return search_weights && search_weights->rows() == whitened.cols() && search_weights->cols() == whitened.rows();
}

std::size_t StyleBank::SearchWeightsBytes() const { return search_weights ? search_weights->bytes() : 0; }

std::size_t StyleBank::MemoryBytes() const {
  return sizeof(StyleBank) + model_id.size() +
         sizeof(float) * (statistics.mean.size() + statistics.whiten.size() + statistics.colour.size() + 3 * clip_statistics.whiten.size() +
                          whitened.size() + height.size() + speed.size() + standing.size() + arm_reach.size() + mean_pose.size() +
                          patch_norm.size()) +
         sizeof(int) * patch_start.size() + SearchWeightsBytes();
}

absl::StatusOr<StyleBank> BuildStyleBank(const Model& model, const Clip& style, int patch_frames) {
  const FeatureLayout& layout = model.layout;
  if (patch_frames == 0) patch_frames = DefaultPatchFrames(layout.frame_rate);
  if (patch_frames < MinimumPatchFrames(model))
    return absl::InvalidArgumentError(absl::StrCat("patch of ", patch_frames, " frames is too short for the encoder's ",
                                                   model.weights.kernel, "-frame kernel: at least ",
                                                   MinimumPatchFrames(model), " frames"));
  std::optional<Clip> resampled;
  if (!SameFrameRate(style.frame_rate, layout.frame_rate))
    resampled = Resample(style, layout.frame_rate);
  const Clip& clip = resampled ? *resampled : style;
  if (clip.num_frames < patch_frames)
    return absl::InvalidArgumentError(absl::StrCat("style clip is too short: ", clip.num_frames, " frames at ",
                                                   layout.frame_rate, " frames/s, shorter than one patch of ",
                                                   patch_frames, " frames"));
  // The clip and its mirror are independent until the statistics: one thread each when two
  // are free (a registration's latency), the same work in turn otherwise.
  absl::StatusOr<Features> halves[2];
  RowMatrixXf latents[2];
#pragma omp parallel for num_threads(std::min(2, omp_get_max_threads())) schedule(static, 1)
  for (int half = 0; half < 2; ++half) {
    halves[half] = half == 0 ? ToFeatures(layout, clip) : ToFeatures(layout, MirrorClip(MakeMirror(layout), layout, clip));
    if (halves[half].ok()) latents[half] = EncodeFeatures(model, *halves[half]);
  }
  if (!halves[0].ok()) return absl::InvalidArgumentError(absl::StrCat("style: ", halves[0].status().message()));
  if (!halves[1].ok()) return halves[1].status();
  const Features *features = &*halves[0], *mirrored = &*halves[1];
  const RowMatrixXf &z = latents[0], &zm = latents[1];

  StyleBank bank;
  bank.model_id = model.id;
  bank.patch_frames = patch_frames;
  bank.frame_rate = layout.frame_rate;
  bank.clip_frames = clip.num_frames;
  bank.cadence = Cadence(layout, clip);
  bank.statistics = FitLatentStatistics({&z, &zm});
  bank.clip_statistics = FitLatentStatistics({&z});
  bank.whitened.resize(2 * z.rows(), z.cols());
  bank.whitened << Whiten(bank.statistics, z), Whiten(bank.statistics, zm);
  for (const Features* f : {features, mirrored})
    for (int i = 0; i < f->num_frames(); ++i) {
      bank.height.push_back(static_cast<float>(f->trajectory(i, kHeight)));
      bank.speed.push_back(static_cast<float>(std::hypot(f->trajectory(i, kForwardVelocity), f->trajectory(i, kLeftVelocity))));
    }
  if (const FootJoints feet = FindFeet(layout); feet.ok()) {
    // The mirror steps where the clip does (its lead is the clip's, negated).
    const std::vector<float> standing = StandingOfLead(FootLead(layout, feet, clip));
    bank.standing = standing;
    bank.standing.insert(bank.standing.end(), standing.begin(), standing.end());
  }
  if (auto chains = FindArmChains(model); chains.ok()) {
    bank.arm_reach.resize(2 * clip.num_frames, kArmReachValues);
    bank.arm_reach << ArmReachOf(layout, *chains, features->pose), ArmReachOf(layout, *chains, mirrored->pose);
  }
  bank.mean_pose = 0.5f * (features->pose.colwise().mean() + mirrored->pose.colwise().mean());
  BuildPatches(&bank);
  return bank;
}

bool StyleBankIsCurrent(const Model& model, const StyleBank& bank) {
  // The tables BuildStyleBank fills, under the conditions it fills them.
  if (bank.standing.empty() && FindFeet(model.layout).ok()) return false;
  if (bank.arm_reach.rows() == 0 && FindArmChains(model).ok()) return false;
  return bank.mean_pose.size() > 0;
}

StyleBank WithPatchFrames(const StyleBank& bank, int patch_frames) {
  StyleBank out = bank;
  out.patch_frames = std::min(patch_frames, bank.clip_frames);
  BuildPatches(&out);
  return out;
}

TensorFile StyleBankToTensorFile(const StyleBank& bank) {
  const std::int64_t latent = bank.whitened.cols();
  TensorFile file;
  file.tensors["statistics.mean"] = F32({latent}, Values(bank.statistics.mean));
  file.tensors["statistics.whiten"] = F32({latent, latent}, Values(bank.statistics.whiten));
  file.tensors["statistics.colour"] = F32({latent, latent}, Values(bank.statistics.colour));
  file.tensors["clip_statistics.mean"] = F32({latent}, Values(bank.clip_statistics.mean));
  file.tensors["clip_statistics.whiten"] = F32({latent, latent}, Values(bank.clip_statistics.whiten));
  file.tensors["clip_statistics.colour"] = F32({latent, latent}, Values(bank.clip_statistics.colour));
  file.tensors["whitened"] = F32({bank.whitened.rows(), latent}, Values(bank.whitened));
  file.tensors["height"] = F32({static_cast<std::int64_t>(bank.height.size())},
                               std::vector<double>(bank.height.begin(), bank.height.end()));
  file.tensors["speed"] = F32({static_cast<std::int64_t>(bank.speed.size())},
                              std::vector<double>(bank.speed.begin(), bank.speed.end()));
  if (!bank.standing.empty())
    file.tensors["standing"] = F32({static_cast<std::int64_t>(bank.standing.size())},
                                   std::vector<double>(bank.standing.begin(), bank.standing.end()));
  if (bank.arm_reach.rows() > 0) file.tensors["arm_reach"] = F32({bank.arm_reach.rows(), kArmReachValues}, Values(bank.arm_reach));
  if (bank.mean_pose.size() > 0) file.tensors["mean_pose"] = F32({bank.mean_pose.size()}, Values(bank.mean_pose));
  file.metadata["format"] = kFormat;
  file.metadata["version"] = std::to_string(kVersion);
  file.metadata["model_id"] = bank.model_id;
  file.metadata["patch_frames"] = std::to_string(bank.patch_frames);
  // %.17g: the values must read back exactly (StrCat keeps only 6 digits).
  file.metadata["frame_rate"] = absl::StrFormat("%.17g", bank.frame_rate);
  file.metadata["clip_frames"] = std::to_string(bank.clip_frames);
  file.metadata["cadence"] = absl::StrFormat("%.17g", bank.cadence);
  return file;
}

absl::StatusOr<StyleBank> StyleBankFromTensorFile(const TensorFile& file, const std::string& source) {
  auto error = [&](const std::string& what) { return absl::InvalidArgumentError(absl::StrCat(source, ": ", what)); };
  auto meta = [&](const std::string& key) -> const std::string* {
    auto it = file.metadata.find(key);
    return it == file.metadata.end() ? nullptr : &it->second;
  };
  const std::string* format = meta("format");
  if (format == nullptr || *format != kFormat) return error(absl::StrCat("not a style bank (metadata format is not '", kFormat, "')"));
  const std::string* version = meta("version");
  if (version == nullptr || *version != std::to_string(kVersion))
    return error(absl::StrCat("style bank version ", version ? *version : "none", ", this build reads ", kVersion));
  StyleBank bank;
  for (const char* key : {"model_id", "patch_frames", "frame_rate", "clip_frames", "cadence"})
    if (meta(key) == nullptr) return error(absl::StrCat("missing metadata '", key, "'"));
  try {
    bank.model_id = *meta("model_id");
    bank.patch_frames = std::stoi(*meta("patch_frames"));
    bank.frame_rate = std::stod(*meta("frame_rate"));
    bank.clip_frames = std::stoi(*meta("clip_frames"));
    bank.cadence = std::stod(*meta("cadence"));
  } catch (const std::exception&) {
    return error("metadata patch_frames, frame_rate, clip_frames or cadence is not a number");
  }
  auto tensor = [&](const std::string& name) -> const Tensor* {
    auto it = file.tensors.find(name);
    return it == file.tensors.end() ? nullptr : &it->second;
  };
  const Tensor* mean = tensor("statistics.mean");
  const Tensor* whiten = tensor("statistics.whiten");
  const Tensor* colour = tensor("statistics.colour");
  const Tensor* whitened = tensor("whitened");
  const Tensor* height = tensor("height");
  const Tensor* speed = tensor("speed");
  const Tensor* clip_mean = tensor("clip_statistics.mean");
  const Tensor* clip_whiten = tensor("clip_statistics.whiten");
  const Tensor* clip_colour = tensor("clip_statistics.colour");
  if (!mean || !whiten || !colour || !whitened || !height || !speed || !clip_mean || !clip_whiten || !clip_colour) return error("missing one of the style bank's tensors");
  if (mean->shape.size() != 1) return error("statistics.mean must have one dimension");
  const std::int64_t latent = mean->shape[0];
  const std::int64_t frames = 2 * static_cast<std::int64_t>(bank.clip_frames);
  auto expect = [&](const Tensor* t, const std::string& name, std::vector<std::int64_t> shape) -> absl::Status {
    if (t->shape == shape) return absl::OkStatus();
    return error(absl::StrCat(name, " has the wrong shape for ", bank.clip_frames, " frames of ", latent, " latents"));
  };
  for (auto s : {expect(whiten, "statistics.whiten", {latent, latent}), expect(colour, "statistics.colour", {latent, latent}),
                 expect(whitened, "whitened", {frames, latent}), expect(height, "height", {frames}),
                 expect(speed, "speed", {frames}),
                 expect(clip_mean, "clip_statistics.mean", {latent}),
                 expect(clip_whiten, "clip_statistics.whiten", {latent, latent}),
                 expect(clip_colour, "clip_statistics.colour", {latent, latent})})
    if (!s.ok()) return s;
  if (bank.patch_frames < 1 || bank.clip_frames < bank.patch_frames || bank.frame_rate <= 0)
    return error("patch_frames, clip_frames or frame_rate out of range");
  auto matrix = [](const Tensor& t, Eigen::Index rows, Eigen::Index cols) {
    Eigen::MatrixXf m(rows, cols);
    for (Eigen::Index r = 0; r < rows; ++r)
      for (Eigen::Index c = 0; c < cols; ++c) m(r, c) = static_cast<float>(t.values[r * cols + c]);
    return m;
  };
  bank.statistics.mean = matrix(*mean, 1, latent);
  bank.statistics.whiten = matrix(*whiten, latent, latent);
  bank.statistics.colour = matrix(*colour, latent, latent);
  bank.clip_statistics.mean = matrix(*clip_mean, 1, latent);
  bank.clip_statistics.whiten = matrix(*clip_whiten, latent, latent);
  bank.clip_statistics.colour = matrix(*clip_colour, latent, latent);
  bank.whitened = matrix(*whitened, frames, latent);
  bank.height.assign(height->values.begin(), height->values.end());
  bank.speed.assign(speed->values.begin(), speed->values.end());
  if (const Tensor* arm_reach = tensor("arm_reach")) {  // optional: banks saved before it have none
    if (auto s = expect(arm_reach, "arm_reach", {frames, kArmReachValues}); !s.ok()) return s;
    bank.arm_reach = matrix(*arm_reach, frames, kArmReachValues);
  }
  if (const Tensor* standing = tensor("standing")) {  // optional too
    if (auto s = expect(standing, "standing", {frames}); !s.ok()) return s;
    bank.standing.assign(standing->values.begin(), standing->values.end());
  }
  if (const Tensor* mean_pose = tensor("mean_pose")) {
    if (mean_pose->shape.size() != 1) return error("mean_pose must have one dimension");
    bank.mean_pose = matrix(*mean_pose, 1, mean_pose->shape[0]);
  }
  BuildPatches(&bank);
  return bank;
}

absl::Status SaveStyleBank(const StyleBank& bank, const std::string& path) {
  return WriteTensorFile(StyleBankToTensorFile(bank), path);
}

absl::StatusOr<StyleBank> LoadStyleBank(const std::string& path) {
  auto file = ReadTensorFile(path);
  if (!file.ok()) return file.status();
  return StyleBankFromTensorFile(*file, path);
}

std::string StyleIdOf(const std::string& model_id, const Clip& canonical) {
  Fnv1a h;
  h.Add(model_id);
  h.Add(static_cast<std::uint64_t>(canonical.num_joints()));
  h.Add(static_cast<std::uint64_t>(canonical.num_frames));
  for (std::size_t i = 0; i < canonical.rotations.size(); ++i) {
    // q and -q are one rotation: hash the one with w >= 0.
    const Quat& q = canonical.rotations[i];
    const double sign = q.w() < 0 ? -1 : 1;
    for (double v : {q.w(), q.x(), q.y(), q.z()}) h.AddQuantised(sign * v);
    for (int axis = 0; axis < 3; ++axis) h.AddQuantised(canonical.translations[i][axis]);
  }
  return absl::StrFormat("sty_%016x", h.value());
}

}  // namespace motionstyle
