// motionstyle render: clips as rows of stick figures in an SVG, to compare timing by eye.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_split.h"
#include "cli_support.h"
#include "commands.h"
#include "motionstyle/durable_file.h"
#include "motionstyle/pose_strip.h"
#include "motionstyle/retarget.h"

namespace motionstyle::cli {
namespace {

// The row labels: --labels when given (one per clip), otherwise the file names.
std::vector<std::string> RowLabels(const std::vector<std::string>& files, const std::string& labels) {
  if (labels.empty()) {
    std::vector<std::string> names;
    for (const auto& f : files) names.push_back(std::filesystem::path(f).stem().string());
    return names;
  }
  std::vector<std::string> names = absl::StrSplit(labels, ',');
  if (names.size() != files.size())
    Fail("--labels has " + std::to_string(names.size()) + " labels for " + std::to_string(files.size()) + " clips");
  return names;
}

}  // namespace

void AddRenderCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("render", "Draw BVH clips as rows of stick figures over time (SVG), any rig +Y up in cm");
  struct Args {
    std::vector<std::string> clips;
    std::string out, labels;
    PoseStripOptions options;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("CLIPS", args->clips, "BVH files, one row each")->required()->check(CLI::ExistingFile);
  cmd->add_option("--out", args->out, "Output SVG")->required();
  cmd->add_option("--every", args->options.every, "Frames (of the first clip) between poses")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--frames", args->options.max_frames, "Frames (of the first clip) covered")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--labels", args->labels, "Comma-separated row labels (default: file names)");
  cmd->callback([args] {
    const std::vector<std::string> labels = RowLabels(args->clips, args->labels);
    std::vector<PoseStripRow> rows;
    for (std::size_t i = 0; i < args->clips.size(); ++i) {
      // Every rig drawn +Y up in centimetres; a skeleton that is no humanoid as it is.
      Clip clip = LoadClipOrExit(args->clips[i]);
      if (auto rig = FindRig(clip); rig.ok()) clip = InCommonFrame(clip, *rig);
      rows.push_back({labels[i], std::move(clip)});
    }
    if (absl::Status s = WriteFileDurably(args->out, RenderPoseStripSvg(rows, args->options)); !s.ok())
      Fail(std::string(s.message()));
    std::printf("%s: %zu rows, a pose every %d frames over %d frames\n", args->out.c_str(), rows.size(),
                args->options.every, args->options.max_frames);
  });
}

}  // namespace motionstyle::cli
