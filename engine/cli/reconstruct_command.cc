// motionstyle reconstruct: encode then decode a clip, to see what the model keeps.
#include <chrono>
#include <cstdio>

#include "cli_support.h"
#include "commands.h"
#include "motionstyle/metrics.h"
#include "motionstyle/motion_codec.h"

namespace motionstyle::cli {

void AddReconstructCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("reconstruct", "Encode then decode a BVH clip (root trajectory kept)");
  struct Args { std::string in, out, model; };
  auto args = std::make_shared<Args>();
  cmd->add_option("--in", args->in, "Input BVH")->required()->check(CLI::ExistingFile);
  cmd->add_option("--out", args->out, "Output BVH")->required();
  cmd->add_option("--model", args->model, "Model file (default: the bundled model)");
  cmd->callback([args] {
    const Model model = LoadModelOrExit(args->model);
    Bvh layout;
    const Clip clip = LoadClipOrExit(args->in, &layout);
    const auto start = std::chrono::steady_clock::now();
    auto out = ReconstructClip(model, clip);
    if (!out.ok()) Fail(args->in + ": " + std::string(out.status().message()));
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    auto bvh = BvhFromClip(*out, layout);
    if (!bvh.ok()) Fail(std::string(bvh.status().message()));
    if (auto s = WriteBvhFile(*bvh, args->out); !s.ok()) Fail(std::string(s.message()));
    std::printf("%s: %d frames reconstructed in %.1f ms, mean joint-position error %.3f\n", args->out.c_str(),
                out->num_frames, ms, MeanJointPositionError(model.layout, clip, *out));
  });
}

}  // namespace motionstyle::cli
