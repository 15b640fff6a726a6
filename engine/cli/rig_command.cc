// motionstyle rig: the humanoid roles of a BVH file's skeleton.
// motionstyle retarget: a clip moved onto the model's skeleton or onto another file's rig.
#include <cstdio>

#include "cli_support.h"
#include "commands.h"
#include "motionstyle/model_rig.h"

namespace motionstyle::cli {

void AddRigCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("rig", "Print the humanoid roles, convention, units and up axis found in a BVH file "
                                        "(fails on a skeleton that is not a humanoid, naming the missing roles)");
  struct Args {
    std::string path;
    RigArgs rig;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("file", args->path, "BVH file")->required()->check(CLI::ExistingFile);
  AddRigOptions(cmd, &args->rig);
  cmd->callback([args] {
    const Clip clip = LoadClipOrExit(args->path);
    auto rig = FindRig(clip, RigOptionsOrExit(args->rig));
    if (!rig.ok()) Fail(args->path + ": " + std::string(rig.status().message()));
    std::printf("%s: %d joints, %d frames at %g frames/s\n%s", args->path.c_str(), clip.num_joints(), clip.num_frames,
                clip.frame_rate, DescribeRig(clip.skeleton, *rig).c_str());
  });
}

void AddRetargetCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("retarget", "Move a clip onto the model's skeleton, or onto another file's rig (--to-rig)");
  struct Args {
    std::string in, out, to_rig, model;
    RigArgs rig, to;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("--in", args->in, "Source BVH, any humanoid rig")->required()->check(CLI::ExistingFile);
  cmd->add_option("--out", args->out, "Output BVH")->required();
  cmd->add_option("--to-rig", args->to_rig, "A BVH whose rig (hierarchy, offsets, channels) the output takes "
                                            "(default: the model's skeleton)")->check(CLI::ExistingFile);
  cmd->add_option("--model", args->model, "Model file whose skeleton is the default target (default: the bundled model)");
  AddRigOptions(cmd, &args->rig);
  cmd->add_option("--to-map", args->to.map_path, "Rig map of --to-rig")->check(CLI::ExistingFile);
  cmd->callback([args] {
    const Model model = LoadModelOrExit(args->model);
    const Clip in = LoadClipOrExit(args->in);
    const RigBinding source = BindRigOrExit(model, in, args->in, RigOptionsOrExit(args->rig));
    Bvh layout = DefaultChannelLayout(model.layout);
    Clip out;
    if (args->to_rig.empty()) {
      out = ToModelRig(source, in);
    } else {
      const Clip to = LoadClipOrExit(args->to_rig, &layout);
      // Joints no role maps stay in the target's reference pose.
      out = RigToRig(source, BindRigOrExit(model, to, args->to_rig, RigOptionsOrExit(args->to)), in);
    }
    auto bvh = BvhFromClip(out, layout);
    if (!bvh.ok()) Fail(std::string(bvh.status().message()));
    bvh->frame_time = 1 / out.frame_rate;
    if (auto s = WriteBvhFile(*bvh, args->out); !s.ok()) Fail(std::string(s.message()));
    std::printf("%s: %d frames on %s (%d joints); source rig: %s\n", args->out.c_str(), out.num_frames,
                args->to_rig.empty() ? "the model's skeleton" : args->to_rig.c_str(), out.num_joints(),
                source.retargeted ? (source.user.rig.convention + ", " + source.user.rig.units + ", up " + source.user.rig.up).c_str()
                                  : "the model's own");
  });
}

}  // namespace motionstyle::cli
