#include "motionstyle/training_data.h"

#include "motionstyle/fnv1a.h"

#include <algorithm>
#include <filesystem>

#include "absl/strings/str_cat.h"
#include "motionstyle/bvh.h"
#include "motionstyle/mirror.h"

namespace motionstyle {
absl::StatusOr<std::vector<std::string>> FindBvhFiles(const std::vector<std::string>& folders) {
  std::vector<std::string> files;
  for (const std::string& folder : folders) {
    std::error_code ec;
    if (!std::filesystem::is_directory(folder, ec)) return absl::NotFoundError(absl::StrCat(folder, ": not a folder"));
    std::vector<std::string> found;
    for (auto it = std::filesystem::recursive_directory_iterator(folder, ec);
         !ec && it != std::filesystem::recursive_directory_iterator(); it.increment(ec)) {
      std::string ext = it->path().extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
      if (it->is_regular_file() && ext == ".bvh") found.push_back(it->path().string());
    }
    if (ec) return absl::NotFoundError(absl::StrCat(folder, ": ", ec.message()));
    if (found.empty()) return absl::NotFoundError(absl::StrCat(folder, ": no .bvh files"));
    std::sort(found.begin(), found.end());
    files.insert(files.end(), found.begin(), found.end());
  }
  return files;
}

bool IsValidationFile(const std::string& file_name, double fraction) {
  Fnv1a h(Fnv1a::kFileBasis);  // stable across platforms and runs
  h.AddBytes(file_name);
  return static_cast<double>(h.value() % 10000) < fraction * 10000;
}

absl::StatusOr<TrainingData> LoadTrainingData(const std::vector<std::string>& folders, double validation_fraction,
                                              const std::function<void(const std::string&)>& log) {
  auto found = FindBvhFiles(folders);
  if (!found.ok()) return found.status();
  const std::vector<std::string> files = *std::move(found);
  log(absl::StrCat("reading ", files.size(), " BVH files"));

  std::vector<absl::StatusOr<Clip>> clips(files.size(), absl::UnknownError("not read"));
#pragma omp parallel for schedule(dynamic)
  for (std::size_t i = 0; i < files.size(); ++i) {
    auto bvh = ReadBvhFile(files[i]);
    clips[i] = bvh.ok() ? ClipFromBvh(*bvh) : absl::StatusOr<Clip>(bvh.status());
  }
  for (std::size_t i = 0; i < files.size(); ++i)
    if (!clips[i].ok()) return clips[i].status();

  auto layout = MakeFeatureLayout(clips[0]->skeleton, clips[0]->frame_rate);
  if (!layout.ok()) return layout.status();
  TrainingData data;
  data.layout = *layout;
  std::vector<Clip> train_clips;
  for (std::size_t i = 0; i < files.size(); ++i) {
    Clip& clip = *clips[i];
    if (const std::string mismatch = DescribeSkeletonMismatch(data.layout, clip.skeleton); !mismatch.empty())
      return absl::InvalidArgumentError(absl::StrCat(files[i], ": skeleton differs from ", files[0], ": ", mismatch));
    if (!SameFrameRate(clip.frame_rate, data.layout.frame_rate)) clip = Resample(clip, data.layout.frame_rate);
    clip.skeleton.offsets = data.layout.skeleton.offsets;  // one skeleton for all (the hips' offset varies by file)
    const std::string name = std::filesystem::path(files[i]).filename().string();
    if (IsValidationFile(name, validation_fraction)) {
      data.validation_files.push_back(files[i]);
      data.validation_clips.push_back(std::move(clip));
    } else {
      data.train_files.push_back(files[i]);
      train_clips.push_back(std::move(clip));
    }
  }
  if (train_clips.empty()) return absl::InvalidArgumentError("no training files left after the validation split");

  std::vector<const Clip*> originals;
  for (const Clip& c : train_clips) originals.push_back(&c);
  FitReference(originals, &data.layout);
  const Mirror mirror = MakeMirror(data.layout);
  const std::size_t count = train_clips.size();
  for (std::size_t i = 0; i < count; ++i) train_clips.push_back(MirrorClip(mirror, data.layout, train_clips[i]));

  std::vector<RowMatrixXf> raw(train_clips.size());
  std::vector<absl::Status> errors(train_clips.size());
#pragma omp parallel for schedule(dynamic)
  for (std::size_t i = 0; i < train_clips.size(); ++i) {
    auto features = ToFeatures(data.layout, train_clips[i]);
    if (features.ok()) raw[i] = std::move(features->pose);
    else errors[i] = features.status();
  }
  for (const auto& e : errors)
    if (!e.ok()) return e;
  std::vector<const RowMatrixXf*> pointers;
  for (const auto& m : raw) pointers.push_back(&m);
  // One scale per joint; 0.01 rad: below that a joint is still, do not amplify its noise.
  data.normalisation = FitNormalisation(pointers, 3, 0.01f);
  for (auto& m : raw) {
    data.train_frames += m.rows();
    data.train.push_back(data.normalisation.Apply(m));
  }
  for (const Clip& c : data.validation_clips) {
    auto features = ToFeatures(data.layout, c);
    if (!features.ok()) return features.status();
    data.validation.push_back(data.normalisation.Apply(features->pose));
    data.validation_features.push_back(*std::move(features));
  }
  log(absl::StrCat(data.train_files.size(), " training files (", data.train_frames, " frames with mirrors), ",
                   data.validation_files.size(), " validation files"));
  return data;
}

}  // namespace motionstyle
