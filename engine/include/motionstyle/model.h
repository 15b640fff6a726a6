// A trained model: feature layout, normalisation and autoencoder weights in one file.
//
// The file is a tensor_file.h (safetensors) file. Tensors use PyTorch's layouts so Python
// can load them into torch.nn.Conv1d directly:
//   encoder.conv1.weight [hidden, pose_dim, kernel]   encoder.conv1.bias [hidden]
//   encoder.conv2.weight [latent, hidden, 1]          encoder.conv2.bias [latent]
//   normalisation.mean / normalisation.scale [pose_dim]
//   skeleton.offsets / skeleton.end_sites [joints, 3] (F64)
//   features.reference [rotating joints, 4] (w, x, y, z; F64)   features.lateral_axis [3]
// and the metadata holds format, version, the skeleton's names, parents and end-site flags,
// the feature layout's joints, frame rate, the architecture and the provenance (JSON text).
#pragma once

#include <map>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "motionstyle/autoencoder.h"
#include "motionstyle/feature_layout.h"
#include "motionstyle/normalisation.h"
#include "motionstyle/tensor_file.h"

namespace motionstyle {

struct Model {
  FeatureLayout layout;
  Normalisation normalisation;
  AutoencoderWeights weights;
  // Free-form facts about how the model was made: data, command, date, training time,
  // validation error. Saved and loaded as-is.
  std::map<std::string, std::string> provenance;
  // The file's checksum: identifies the model's exact weights (set by LoadModel).
  std::string id;
};

// The tensors and metadata of `model`.
TensorFile ModelToTensorFile(const Model& model);

// Rebuilds a model from a file's tensors, checking that every part is present and that the
// shapes agree with each other (pose_dim = 3 x rotating joints, kernel odd, parents valid,
// ...). `source` names the file in errors. Extra tensors (a checkpoint's optimiser state)
// are ignored.
absl::StatusOr<Model> ModelFromTensorFile(const TensorFile& file, const std::string& source);

absl::Status SaveModel(const Model& model, const std::string& path);
absl::StatusOr<Model> LoadModel(const std::string& path);

// $MOTIONSTYLE_MODEL when set, otherwise the bundled models/default.safetensors.
std::string DefaultModelPath();

// The neutral walk streams whiten with until their own statistics take over
// (StreamOptions::neutral_prior): $MOTIONSTYLE_NEUTRAL_PRIOR when set, otherwise the bundled
// examples/dataset-2_walk_normal_001.bvh, installed beside the model as neutral_walk.bvh.
std::string DefaultNeutralPriorPath();

}  // namespace motionstyle
