#include "motionstyle/model.h"

#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"

namespace motionstyle {
namespace {

using nlohmann::json;
constexpr const char* kFormat = "motionstyle-model";
constexpr int kVersion = 1;

Tensor MakeTensor(DType dtype, std::vector<std::int64_t> shape, std::vector<double> values) {
  Tensor t;
  t.dtype = dtype;
  t.shape = std::move(shape);
  t.values = std::move(values);
  return t;
}

std::vector<double> Vec3List(const std::vector<Vec3>& v) {
  std::vector<double> out;
  for (const Vec3& x : v) out.insert(out.end(), {x.x(), x.y(), x.z()});
  return out;
}

template <typename Matrix>
std::vector<double> Flatten(const Matrix& m) {
  std::vector<double> out(m.size());
  for (Eigen::Index i = 0; i < m.size(); ++i) out[i] = m.data()[i];
  return out;
}

// Reads what the file must have, with errors that say which part is missing or wrong.
class Reader {
 public:
  Reader(const TensorFile& file, const std::string& source) : file_(file), source_(source) {}

  absl::Status Error(const std::string& what) const { return absl::InvalidArgumentError(absl::StrCat(source_, ": ", what)); }

  absl::StatusOr<const Tensor*> Get(const std::string& name, std::vector<std::int64_t> shape) const {
    auto it = file_.tensors.find(name);
    if (it == file_.tensors.end()) return Error(absl::StrCat("missing tensor '", name, "'"));
    if (it->second.shape != shape)
      return Error(absl::StrCat("tensor '", name, "': expected shape ", json(shape).dump(), ", got ",
                                json(it->second.shape).dump()));
    return &it->second;
  }

  absl::StatusOr<json> Meta(const std::string& key) const {
    auto it = file_.metadata.find(key);
    if (it == file_.metadata.end()) return Error(absl::StrCat("missing metadata '", key, "'"));
    json value = json::parse(it->second, nullptr, false);
    if (value.is_discarded()) return Error(absl::StrCat("metadata '", key, "' is not valid JSON"));
    return value;
  }

 private:
  const TensorFile& file_;
  const std::string& source_;
};

#define MS_ASSIGN_OR_RETURN(lhs, expr) \
  auto lhs##_or = (expr);              \
  if (!lhs##_or.ok()) return lhs##_or.status(); \
  auto lhs = *std::move(lhs##_or)

}  // namespace

TensorFile ModelToTensorFile(const Model& model) {
  const FeatureLayout& layout = model.layout;
  const Skeleton& s = layout.skeleton;
  const AutoencoderShape shape = model.weights.shape();
  TensorFile file;
  // w1 is [hidden][kernel][pose_dim] here and [hidden][pose_dim][kernel] in PyTorch.
  std::vector<double> w1(model.weights.w1.size());
  for (int h = 0; h < shape.hidden; ++h)
    for (int k = 0; k < shape.kernel; ++k)
      for (int d = 0; d < shape.pose_dim; ++d)
        w1[(static_cast<std::size_t>(h) * shape.pose_dim + d) * shape.kernel + k] = model.weights.w1(h, k * shape.pose_dim + d);
  file.tensors["encoder.conv1.weight"] = MakeTensor(DType::kF32, {shape.hidden, shape.pose_dim, shape.kernel}, w1);
  file.tensors["encoder.conv1.bias"] = MakeTensor(DType::kF32, {shape.hidden}, Flatten(model.weights.b1));
  file.tensors["encoder.conv2.weight"] = MakeTensor(DType::kF32, {shape.latent, shape.hidden, 1}, Flatten(model.weights.w2));
  file.tensors["encoder.conv2.bias"] = MakeTensor(DType::kF32, {shape.latent}, Flatten(model.weights.b2));
  file.tensors["normalisation.mean"] = MakeTensor(DType::kF32, {shape.pose_dim}, Flatten(model.normalisation.mean));
  file.tensors["normalisation.scale"] = MakeTensor(DType::kF32, {shape.pose_dim}, Flatten(model.normalisation.scale));
  file.tensors["skeleton.offsets"] = MakeTensor(DType::kF64, {s.num_joints(), 3}, Vec3List(s.offsets));
  file.tensors["skeleton.end_sites"] = MakeTensor(DType::kF64, {s.num_joints(), 3}, Vec3List(s.end_sites));
  std::vector<double> reference;
  for (const Quat& q : layout.reference) reference.insert(reference.end(), {q.w(), q.x(), q.y(), q.z()});
  file.tensors["features.reference"] =
      MakeTensor(DType::kF64, {static_cast<std::int64_t>(layout.reference.size()), 4}, reference);
  file.tensors["features.lateral_axis"] = MakeTensor(DType::kF64, {3}, Vec3List({layout.lateral_axis}));

  file.metadata["format"] = kFormat;
  file.metadata["version"] = std::to_string(kVersion);
  file.metadata["skeleton.names"] = json(s.names).dump();
  file.metadata["skeleton.parents"] = json(s.parents).dump();
  file.metadata["skeleton.has_end_site"] = json(std::vector<bool>(s.has_end_site.begin(), s.has_end_site.end())).dump();
  file.metadata["features.trajectory_joint"] = json(layout.trajectory_joint).dump();
  file.metadata["features.rotating_joints"] = json(layout.rotating_joints).dump();
  file.metadata["features.mirror_partner"] = json(layout.mirror_partner).dump();
  file.metadata["frame_rate"] = json(layout.frame_rate).dump();
  file.metadata["architecture"] =
      json{{"pose_dim", shape.pose_dim}, {"hidden", shape.hidden}, {"latent", shape.latent}, {"kernel", shape.kernel}}.dump();
  file.metadata["provenance"] = json(model.provenance).dump();
  return file;
}

absl::StatusOr<Model> ModelFromTensorFile(const TensorFile& file, const std::string& source) {
  const Reader r(file, source);
  auto format = file.metadata.find("format");
  if (format == file.metadata.end() || format->second != kFormat)
    return r.Error(absl::StrCat("expected metadata format '", kFormat, "', got ",
                                format == file.metadata.end() ? "none" : "'" + format->second + "'"));
  auto version = file.metadata.find("version");
  if (version == file.metadata.end() || version->second != std::to_string(kVersion))
    return r.Error(absl::StrCat("expected model format version ", kVersion, ", got ",
                                version == file.metadata.end() ? "none" : version->second));
  Model model;
  try {
    MS_ASSIGN_OR_RETURN(architecture, r.Meta("architecture"));
    AutoencoderShape shape;
    shape.pose_dim = architecture.at("pose_dim").get<int>();
    shape.hidden = architecture.at("hidden").get<int>();
    shape.latent = architecture.at("latent").get<int>();
    shape.kernel = architecture.at("kernel").get<int>();
    if (shape.pose_dim <= 0 || shape.hidden <= 0 || shape.latent <= 0 || shape.kernel <= 0 || shape.kernel % 2 == 0)
      return r.Error(absl::StrCat("architecture ", architecture.dump(), ": sizes must be positive and the kernel odd"));

    MS_ASSIGN_OR_RETURN(names, r.Meta("skeleton.names"));
    MS_ASSIGN_OR_RETURN(parents, r.Meta("skeleton.parents"));
    MS_ASSIGN_OR_RETURN(has_end_site, r.Meta("skeleton.has_end_site"));
    Skeleton& s = model.layout.skeleton;
    s.names = names.get<std::vector<std::string>>();
    s.parents = parents.get<std::vector<int>>();
    const std::vector<bool> ends = has_end_site.get<std::vector<bool>>();
    const int joints = static_cast<int>(s.names.size());
    if (joints == 0 || static_cast<int>(s.parents.size()) != joints || static_cast<int>(ends.size()) != joints)
      return r.Error(absl::StrCat("skeleton: ", joints, " names, ", s.parents.size(), " parents, ", ends.size(),
                                  " end-site flags; expected the same non-zero count"));
    for (int j = 0; j < joints; ++j)
      if (s.parents[j] >= j || (j > 0 && s.parents[j] < 0) || (j == 0 && s.parents[j] != -1))
        return r.Error(absl::StrCat("skeleton: joint ", j, " ('", s.names[j], "') has parent ", s.parents[j],
                                    "; expected -1 for joint 0 and an earlier joint otherwise"));
    s.has_end_site.assign(ends.begin(), ends.end());
    MS_ASSIGN_OR_RETURN(offsets, r.Get("skeleton.offsets", {joints, 3}));
    MS_ASSIGN_OR_RETURN(end_sites, r.Get("skeleton.end_sites", {joints, 3}));
    for (int j = 0; j < joints; ++j) {
      s.offsets.emplace_back(offsets->values[3 * j], offsets->values[3 * j + 1], offsets->values[3 * j + 2]);
      s.end_sites.emplace_back(end_sites->values[3 * j], end_sites->values[3 * j + 1], end_sites->values[3 * j + 2]);
    }

    FeatureLayout& layout = model.layout;
    MS_ASSIGN_OR_RETURN(frame_rate, r.Meta("frame_rate"));
    MS_ASSIGN_OR_RETURN(trajectory, r.Meta("features.trajectory_joint"));
    MS_ASSIGN_OR_RETURN(rotating, r.Meta("features.rotating_joints"));
    MS_ASSIGN_OR_RETURN(partner, r.Meta("features.mirror_partner"));
    layout.frame_rate = frame_rate.get<double>();
    layout.trajectory_joint = trajectory.get<int>();
    layout.rotating_joints = rotating.get<std::vector<int>>();
    layout.mirror_partner = partner.get<std::vector<int>>();
    if (!(layout.frame_rate > 0)) return r.Error(absl::StrCat("frame_rate must be > 0, got ", layout.frame_rate));
    auto valid_joint = [&](int j) { return j >= 0 && j < joints; };
    if (!valid_joint(layout.trajectory_joint)) return r.Error("features.trajectory_joint is not a joint");
    for (int j : layout.rotating_joints)
      if (!valid_joint(j)) return r.Error(absl::StrCat("features.rotating_joints: ", j, " is not a joint"));
    if (static_cast<int>(layout.mirror_partner.size()) != joints)
      return r.Error(absl::StrCat("features.mirror_partner: expected ", joints, " entries, got ", layout.mirror_partner.size()));
    for (int j = 0; j < joints; ++j)
      if (!valid_joint(layout.mirror_partner[j]) || layout.mirror_partner[layout.mirror_partner[j]] != j)
        return r.Error(absl::StrCat("features.mirror_partner: joint ", j, " is not paired consistently"));
    if (layout.pose_dim() != shape.pose_dim)
      return r.Error(absl::StrCat("architecture pose_dim ", shape.pose_dim, " disagrees with 3 x ",
                                  layout.rotating_joints.size(), " rotating joints"));
    const std::int64_t rotating_count = static_cast<std::int64_t>(layout.rotating_joints.size());
    MS_ASSIGN_OR_RETURN(reference, r.Get("features.reference", {rotating_count, 4}));
    for (std::int64_t i = 0; i < rotating_count; ++i) {
      const double* q = &reference->values[4 * i];
      const Quat quat(q[0], q[1], q[2], q[3]);
      if (std::abs(quat.norm() - 1) > 1e-6) return r.Error(absl::StrCat("features.reference ", i, " is not a unit quaternion"));
      layout.reference.push_back(quat);
    }
    MS_ASSIGN_OR_RETURN(lateral, r.Get("features.lateral_axis", {3}));
    layout.lateral_axis = Vec3(lateral->values[0], lateral->values[1], lateral->values[2]);

    MS_ASSIGN_OR_RETURN(w1, r.Get("encoder.conv1.weight", {shape.hidden, shape.pose_dim, shape.kernel}));
    MS_ASSIGN_OR_RETURN(b1, r.Get("encoder.conv1.bias", {shape.hidden}));
    MS_ASSIGN_OR_RETURN(w2, r.Get("encoder.conv2.weight", {shape.latent, shape.hidden, 1}));
    MS_ASSIGN_OR_RETURN(b2, r.Get("encoder.conv2.bias", {shape.latent}));
    MS_ASSIGN_OR_RETURN(mean, r.Get("normalisation.mean", {shape.pose_dim}));
    MS_ASSIGN_OR_RETURN(scale, r.Get("normalisation.scale", {shape.pose_dim}));
    AutoencoderWeights& w = model.weights;
    w = AutoencoderWeights::Zeros(shape);
    for (int h = 0; h < shape.hidden; ++h)
      for (int k = 0; k < shape.kernel; ++k)
        for (int d = 0; d < shape.pose_dim; ++d)
          w.w1(h, k * shape.pose_dim + d) =
              static_cast<float>(w1->values[(static_cast<std::size_t>(h) * shape.pose_dim + d) * shape.kernel + k]);
    for (int i = 0; i < shape.hidden; ++i) w.b1[i] = static_cast<float>(b1->values[i]);
    for (Eigen::Index i = 0; i < w.w2.size(); ++i) w.w2.data()[i] = static_cast<float>(w2->values[i]);
    for (int i = 0; i < shape.latent; ++i) w.b2[i] = static_cast<float>(b2->values[i]);
    model.normalisation.mean.resize(shape.pose_dim);
    model.normalisation.scale.resize(shape.pose_dim);
    for (int i = 0; i < shape.pose_dim; ++i) {
      model.normalisation.mean[i] = static_cast<float>(mean->values[i]);
      model.normalisation.scale[i] = static_cast<float>(scale->values[i]);
      if (!(model.normalisation.scale[i] > 0)) return r.Error(absl::StrCat("normalisation.scale ", i, " must be > 0"));
    }
    MS_ASSIGN_OR_RETURN(provenance, r.Meta("provenance"));
    model.provenance = provenance.get<std::map<std::string, std::string>>();
  } catch (const json::exception& e) {
    return r.Error(absl::StrCat("metadata has the wrong form: ", e.what()));
  }
  if (auto it = file.metadata.find("checksum"); it != file.metadata.end()) model.id = it->second;
  return model;
}

absl::Status SaveModel(const Model& model, const std::string& path) {
  return WriteTensorFile(ModelToTensorFile(model), path);
}

absl::StatusOr<Model> LoadModel(const std::string& path) {
  auto file = ReadTensorFile(path);
  if (!file.ok()) return file.status();
  return ModelFromTensorFile(*file, path);
}

std::string DefaultModelPath() {
  if (const char* env = std::getenv("MOTIONSTYLE_MODEL"); env != nullptr && *env != '\0') return env;
  std::error_code ec;
  if (std::filesystem::exists(MOTIONSTYLE_DEFAULT_MODEL, ec)) return MOTIONSTYLE_DEFAULT_MODEL;
  return "/usr/local/share/motionstyle/default.safetensors";
}

std::string DefaultNeutralPriorPath() {
  if (const char* env = std::getenv("MOTIONSTYLE_NEUTRAL_PRIOR"); env != nullptr && *env != '\0') return env;
  std::error_code ec;
  if (std::filesystem::exists(MOTIONSTYLE_DEFAULT_NEUTRAL_PRIOR, ec)) return MOTIONSTYLE_DEFAULT_NEUTRAL_PRIOR;
  return "/usr/local/share/motionstyle/neutral_walk.bvh";
}

}  // namespace motionstyle
