// Trains the autoencoder: Adam on mean squared error of normalised features, random windows,
// mirrored clips as augmentation, validation by file, checkpoints that resume exactly.
#pragma once

#include <cstdint>
#include <ostream>
#include <string>

#include "absl/status/statusor.h"
#include "motionstyle/model.h"
#include "motionstyle/training_data.h"

namespace motionstyle {

struct TrainOptions {
  AutoencoderShape shape;        // pose_dim is taken from the data
  int batch_size = 16;
  int window = 240;              // frames per training window (shorter clips: the whole clip)
  float learning_rate = 1e-3f;   // peak; cosine decay to 5 % of it by the last step
  // Length of the run: `steps` if set, else `epochs` (an epoch is as many windows as cover
  // the training frames once), else `minutes` (the step count that fits is estimated from
  // the first steps and printed, so `steps` can reproduce the run).
  long steps = 0;
  double epochs = 0;
  double minutes = 0;
  // End this invocation after this many steps (0: run to the end); with a checkpoint, a
  // later `resume_from` continues the same schedule, as if never stopped.
  long stop_after = 0;
  std::uint64_t seed = 1;
  std::string checkpoint_path;   // written every `checkpoint_seconds` and at the end
  double checkpoint_seconds = 120;
  std::string resume_from;       // a checkpoint of the same data and shape
  double validate_seconds = 30;  // how often the progress line measures validation error
  std::ostream* progress = nullptr;
  std::map<std::string, std::string> provenance;  // copied into the model
};

struct TrainResult {
  Model model;
  long steps = 0;
  double seconds = 0;
  double validation_mse = 0;     // normalised feature units
  double validation_cm = 0;      // mean joint-position error, root from the ground truth
};

// Deterministic for a seed and thread count (given `steps` or `epochs`). Stops with
// FAILED_PRECONDITION naming the step when the loss stops being finite.
absl::StatusOr<TrainResult> Train(const TrainingData& data, const TrainOptions& options);

// Validation error of `model` on `data`'s validation files: {normalised MSE, cm}.
std::pair<double, double> ValidationError(const Model& model, const TrainingData& data);

}  // namespace motionstyle
