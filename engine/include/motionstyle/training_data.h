// Motion capture folders turned into what the trainer consumes: a feature layout fitted to
// the data, normalisation statistics, and normalised feature sequences split by file.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "motionstyle/autoencoder.h"
#include "motionstyle/clip.h"
#include "motionstyle/features.h"
#include "motionstyle/feature_layout.h"
#include "motionstyle/normalisation.h"

namespace motionstyle {

struct TrainingData {
  FeatureLayout layout;              // reference pose fitted to the training files
  Normalisation normalisation;       // fitted to the training features (with mirrors)
  std::vector<std::string> train_files, validation_files;
  std::vector<RowMatrixXf> train;    // normalised; every training clip and its mirror
  std::vector<RowMatrixXf> validation;        // normalised; validation clips (no mirrors)
  std::vector<Clip> validation_clips;         // as read, at the layout's frame rate
  std::vector<Features> validation_features;  // their features (for the trajectory)
  long train_frames = 0;
};

// True when `file_name` (a base name) is held out for validation: about `fraction` of all
// names, chosen by a hash of the name so the split is stable as files are added.
bool IsValidationFile(const std::string& file_name, double fraction);

// Every *.bvh file (any case) below each folder, recursively, sorted; NOT_FOUND when a
// folder is missing or holds none.
absl::StatusOr<std::vector<std::string>> FindBvhFiles(const std::vector<std::string>& folders);

// Reads every *.bvh below each folder (recursively), in parallel. All files must share one
// skeleton (the error names the file and the joints that differ); clips are resampled to the
// first file's frame rate. `log` receives one-line progress messages.
absl::StatusOr<TrainingData> LoadTrainingData(const std::vector<std::string>& folders,
                                              double validation_fraction,
                                              const std::function<void(const std::string&)>& log);

}  // namespace motionstyle
