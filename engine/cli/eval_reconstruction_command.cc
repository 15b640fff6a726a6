// motionstyle eval-reconstruction: how well the model reconstructs real clips, by content.
#include <cstdio>
#include <filesystem>
#include <map>

#include "cli_support.h"
#include "commands.h"
#include "motionstyle/metrics.h"
#include "motionstyle/motion_codec.h"
#include "motionstyle/training_data.h"

namespace motionstyle::cli {
namespace {

// "dataset-2_walk-turn-left_active_012.bvh" -> "walk-turn-left"; other names -> "all".
std::string ContentOf(const std::string& file_name) {
  const auto first = file_name.find('_');
  if (first == std::string::npos) return "all";
  const auto second = file_name.find('_', first + 1);
  if (second == std::string::npos) return "all";
  return file_name.substr(first + 1, second - first - 1);
}

}  // namespace

void AddEvalReconstructionCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("eval-reconstruction",
                                 "Mean joint-position error of encode+decode over BVH folders, by content");
  struct Args {
    std::vector<std::string> data;
    std::string model;
    bool validation_only = false;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("--data", args->data, "Folders of BVH files")->required()->expected(1, -1);
  cmd->add_option("--model", args->model, "Model file (default: the bundled model)");
  cmd->add_flag("--validation-only", args->validation_only,
                "Only the files the model's training held out (by name, as `train` splits them)");
  cmd->callback([args] {
    const Model model = LoadModelOrExit(args->model);
    double fraction = 0.1;
    if (auto it = model.provenance.find("validation_fraction"); it != model.provenance.end()) fraction = std::stod(it->second);
    std::vector<std::string> files;
    auto all_files = FindBvhFiles(args->data);
    if (!all_files.ok()) Fail(std::string(all_files.status().message()));
    for (const auto& f : *all_files)
      if (!args->validation_only || IsValidationFile(std::filesystem::path(f).filename().string(), fraction))
        files.push_back(f);
    if (files.empty()) Fail("no BVH files to evaluate");
    std::vector<double> error(files.size()), frames(files.size());
    std::vector<std::string> failure(files.size());
#pragma omp parallel for schedule(dynamic)
    for (std::size_t i = 0; i < files.size(); ++i) {
      auto bvh = ReadBvhFile(files[i]);
      auto clip = bvh.ok() ? ClipFromBvh(*bvh) : absl::StatusOr<Clip>(bvh.status());
      auto out = clip.ok() ? ReconstructClip(model, *clip) : absl::StatusOr<Clip>(clip.status());
      if (!out.ok()) {
        failure[i] = std::string(out.status().message());
        continue;
      }
      error[i] = MeanJointPositionError(model.layout, *clip, *out);
      frames[i] = clip->num_frames;
    }
    struct Row { int files = 0; double frames = 0, weighted = 0; };
    std::map<std::string, Row> rows;
    Row all;
    for (std::size_t i = 0; i < files.size(); ++i) {
      if (!failure[i].empty()) Fail(failure[i]);
      for (Row* r : {&rows[ContentOf(std::filesystem::path(files[i]).filename().string())], &all}) {
        r->files += 1;
        r->frames += frames[i];
        r->weighted += error[i] * frames[i];
      }
    }
    std::printf("| content | files | frames | mean joint error (cm) |\n|---|---:|---:|---:|\n");
    for (const auto& [content, r] : rows)
      std::printf("| %s | %d | %.0f | %.3f |\n", content.c_str(), r.files, r.frames, r.weighted / r.frames);
    std::printf("| **all** | %d | %.0f | **%.3f** |\n", all.files, all.frames, all.weighted / all.frames);
  });
}

}  // namespace motionstyle::cli
