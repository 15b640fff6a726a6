// motionstyle stylize: a source clip in the manner and timing of one or more style clips.
#include <chrono>
#include <cstdio>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "cli_support.h"
#include "commands.h"
#include "motionstyle/body_mask.h"
#include "motionstyle/durable_file.h"
#include "motionstyle/style_bank.h"
#include "motionstyle/stylizer.h"
#include "motionstyle/time_map.h"
#include "style_flags.h"

namespace motionstyle::cli {
namespace {

// "2", "2s" or "2.5 s" -> seconds.
double ParseSeconds(const std::string& text, const std::string& option) {
  absl::string_view v = absl::StripAsciiWhitespace(text);
  absl::ConsumeSuffix(&v, "s");
  double seconds;
  if (!absl::SimpleAtod(absl::StripAsciiWhitespace(v), &seconds) || !(seconds >= 0))
    Fail(option + ": expected a time in seconds such as 2 or 1.5s, got '" + text + "'");
  return seconds;
}

// "0.7" (constant) or "0:0,2:0,3.5:1" (seconds:value knots).
Curve ParseCurve(const std::string& text, const std::string& option) {
  std::vector<std::pair<double, double>> knots;
  for (absl::string_view part : absl::StrSplit(text, ',')) {
    std::vector<absl::string_view> tv = absl::StrSplit(part, ':');
    double t = 0, v;
    const bool ok = tv.size() == 1 ? absl::SimpleAtod(tv[0], &v)
                                   : tv.size() == 2 && absl::SimpleAtod(tv[0], &t) && absl::SimpleAtod(tv[1], &v);
    if (!ok) Fail(option + ": expected a number or seconds:value pairs such as 0:0,2:1, got '" + text + "'");
    knots.emplace_back(t, v);
  }
  Curve curve(knots);
  if (std::string e = curve.Check(); !e.empty()) Fail(option + ": " + e);
  return curve;
}

// A style clip on any humanoid rig, brought onto the model's skeleton and prepared.
StyleBank BankOrExit(const Model& model, const std::string& path, const RigOptions& rig) {
  const Clip clip = LoadClipOrExit(path);
  auto bank = BuildStyleBank(model, ToModelRig(BindRigOrExit(model, clip, path, rig), clip));
  if (!bank.ok()) Fail(path + ": " + std::string(bank.status().message()));
  return *std::move(bank);
}

}  // namespace

void AddStylizeCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("stylize", "Convert a source clip to the manner and timing of style clips");
  struct Args {
    std::string source, out, model, transition_to, at = "0", over = "1.5", strength = "1", root = "source",
                time_map;
    std::vector<std::string> styles, parts, stances;
    std::vector<double> weights;
    bool rigid = false, no_content = false, no_feet = false, no_gestures = false, no_standing = false;
    StylizeOptions options;
    RigArgs rig, style_rig;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("--source", args->source, "Source BVH on any humanoid rig (the content to keep; the output is on its rig)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--style", args->styles, "Style BVH on any humanoid rig; repeat for a blend")->required()->check(CLI::ExistingFile);
  cmd->add_option("--weights", args->weights, "Blend weights, one per --style (e.g. 0.7,0.3)")->delimiter(',');
  cmd->add_option("--parts", args->parts,
                  "Body parts of each --style, in order (e.g. --style A --parts lower-body --style B --parts "
                  "upper-body): a comma-separated union of " +
                      absl::StrJoin(BodyPartNames(), ", ") +
                      " and the model's joint names; joints outside every style's parts keep the source's "
                      "motion (its reconstruction)");
  AddStanceOption(cmd, &args->stances);
  cmd->add_option("--strength", args->strength, "0..1, or a curve of seconds:value knots such as 0:0,2:1")
      ->capture_default_str();
  cmd->add_option("--transition-to", args->transition_to, "Style BVH to move to during the clip")
      ->check(CLI::ExistingFile);
  cmd->add_option("--at", args->at, "Source time the transition starts (s)")->capture_default_str();
  cmd->add_option("--over", args->over, "Duration of the transition (s)")->capture_default_str();
  cmd->add_flag("--rigid", args->rigid, "No elastic stretching (the rigid method)");
  cmd->add_option("--stretch-range", args->options.stretch_range, "Elastic range, fraction of the patch")
      ->capture_default_str();
  cmd->add_option("--stretch-step", args->options.stretch_step_seconds, "Elastic step (s)")->capture_default_str();
  cmd->add_option("--tempo-weight", args->options.tempo_weight, "Pull toward the style's cadence (0 = off)")
      ->capture_default_str();
  cmd->add_flag("--no-keep-content", args->no_content, "Do not add the source's slow latent component back");
  cmd->add_option("--smoothing", args->options.smoothing_frames, "Gaussian smoothing of rotations (frames, 0 = off)")
      ->capture_default_str();
  cmd->add_flag("--no-clean-feet", args->no_feet, "Skip the foot-contact clean-up (two-bone IK on contacts)");
  cmd->add_flag("--no-keep-gestures", args->no_gestures,
                "Let the style take the arms everywhere (by default an arm whose hand is far from every hand of "
                "the style clip, a wave or a raise, keeps the source's motion and timing)");
  cmd->add_flag("--no-keep-standing", args->no_standing,
                "Let the style's legs step everywhere (by default where the source stands, its feet not "
                "stepping, the pelvis and legs keep the source's motion with the style's stance)");
  cmd->add_option("--gesture-near", args->options.gesture_near,
                  "Gesture term: a hand within this many arm lengths of a style clip's hand takes the style")
      ->capture_default_str();
  cmd->add_option("--gesture-far", args->options.gesture_far,
                  "Gesture term: a hand this many arm lengths from every style hand keeps the source's arm")
      ->capture_default_str();
  cmd->add_option("--foot-strength", args->options.feet.strength, "Pull of the foot clean-up during contacts (0..1)")
      ->check(CLI::Range(0.0, 1.0))->capture_default_str();
  cmd->add_option("--root", args->root, "source: root on the source path at the warped time; "
                                        "stride: along the source path at the style's speed")
      ->check(CLI::IsMember({"source", "stride"}))->capture_default_str();
  cmd->add_option("--time-map", args->time_map, "Write output frame -> source time (CSV)");
  cmd->add_option("--model", args->model, "Model file (default: the bundled model)");
  cmd->add_option("--out", args->out, "Output BVH")->required();
  AddRigOptions(cmd, &args->rig);
  cmd->add_option("--style-map", args->style_rig.map_path, "Rig map of the style clips (JSON role -> joint name)")
      ->check(CLI::ExistingFile);
  cmd->callback([args] {
    for (const auto& [flag, given] : {std::pair<const char*, std::size_t>{"--weights", args->weights.size()},
                                      {"--parts", args->parts.size()}})
      if (absl::Status s = CheckOnePerStyle(flag, given, args->styles.size()); !s.ok()) Fail(std::string(s.message()));
    const auto stances = ParseStances(args->stances, args->styles.size());
    if (!stances.ok()) Fail(std::string(stances.status().message()));
    const Model model = LoadModelOrExit(args->model);
    Bvh layout;
    const Clip source = LoadClipOrExit(args->source, &layout);
    const RigBinding rig = BindRigOrExit(model, source, args->source, RigOptionsOrExit(args->rig));
    const RigOptions style_rig = RigOptionsOrExit(args->style_rig);
    StylizeOptions options = args->options;
    options.elastic = !args->rigid;
    options.keep_content = !args->no_content;
    options.clean_up_feet = !args->no_feet;
    options.keep_gestures = !args->no_gestures;
    options.keep_standing = !args->no_standing;
    options.root = args->root == "stride" ? RootMode::kStyleStride : RootMode::kSourceTime;
    options.strength = ParseCurve(args->strength, "--strength");

    const auto start = std::chrono::steady_clock::now();
    std::vector<StyleBank> banks;
    for (const std::string& path : args->styles) banks.push_back(BankOrExit(model, path, style_rig));
    if (!args->transition_to.empty()) banks.push_back(BankOrExit(model, args->transition_to, style_rig));
    std::vector<WeightedStyle> styles;
    const double at = ParseSeconds(args->at, "--at"), over = ParseSeconds(args->over, "--over");
    for (std::size_t i = 0; i < args->styles.size(); ++i) {
      const double w = args->weights.empty() ? 1.0 : args->weights[i];
      BodyMask mask;
      if (!args->parts.empty()) {
        auto made = MakeBodyMask(model, args->parts[i]);
        if (!made.ok()) Fail("--parts " + args->parts[i] + ": " + std::string(made.status().message()));
        mask = *std::move(made);
      }
      styles.push_back({&banks[i], args->transition_to.empty() ? Curve::Constant(w) : Curve::Ramp(w, 0, at, over),
                        std::move(mask), (*stances)[i]});
    }
    if (!args->transition_to.empty()) styles.push_back({&banks.back(), Curve::Ramp(0, 1, at, over)});
    auto result = Stylize(model, ToModelRig(rig, source), styles, options);
    if (!result.ok()) Fail(std::string(result.status().message()));
    const Clip out = FromModelRig(rig, result->clip, source, result->source_time);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();

    auto bvh = BvhFromClip(out, layout);
    if (!bvh.ok()) Fail(std::string(bvh.status().message()));
    if (auto s = WriteBvhFile(*bvh, args->out); !s.ok()) Fail(std::string(s.message()));
    if (!args->time_map.empty())
      if (absl::Status s = WriteFileDurably(args->time_map, TimeMapCsv(result->source_time, out.frame_rate)); !s.ok())
        Fail(std::string(s.message()));
    std::printf("%s: %d frames from %d source frames, mean stretch %.3f (output/source duration), %.1f ms\n",
                args->out.c_str(), result->clip.num_frames, source.num_frames, result->mean_stretch, ms);
  });
}

}  // namespace motionstyle::cli
