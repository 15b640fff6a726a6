// motionstyle info [MODEL]: what a model file holds.
#include <cstdio>

#include "cli_support.h"
#include "commands.h"

namespace motionstyle::cli {

void AddInfoCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("info", "Print a model's skeleton, architecture and provenance");
  auto path = std::make_shared<std::string>();
  cmd->add_option("model", *path, "Model file (default: the bundled model)");
  cmd->callback([path] {
    const Model model = LoadModelOrExit(*path);
    const FeatureLayout& layout = model.layout;
    const AutoencoderShape shape = model.weights.shape();
    std::printf("model        %s\n", path->empty() ? DefaultModelPath().c_str() : path->c_str());
    std::printf("id           %s\n", model.id.c_str());
    std::printf("frame rate   %g frames/s\n", layout.frame_rate);
    std::printf("network      pose %d -> conv k%d -> %d -> conv k1 -> latent %d (tied decoder)\n", shape.pose_dim,
                shape.kernel, shape.hidden, shape.latent);
    std::printf("joints       %d (trajectory: %s, %zu rotating)\n", layout.skeleton.num_joints(),
                layout.skeleton.names[layout.trajectory_joint].c_str(), layout.rotating_joints.size());
    for (int j = 0; j < layout.skeleton.num_joints(); ++j) {
      const int p = layout.skeleton.parents[j];
      const int m = layout.mirror_partner[j];
      std::printf("  %-14s parent %-14s mirror %s\n", layout.skeleton.names[j].c_str(),
                  p < 0 ? "-" : layout.skeleton.names[p].c_str(), layout.skeleton.names[m].c_str());
    }
    for (const auto& [key, value] : model.provenance) std::printf("%-12s %s\n", key.c_str(), value.c_str());
  });
}

}  // namespace motionstyle::cli
