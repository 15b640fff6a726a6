// motionstyle evaluate: quality measures of a converted clip beside its source and style.
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_support.h"
#include "commands.h"
#include "motionstyle/feature_layout.h"
#include "motionstyle/metrics.h"

namespace motionstyle::cli {
namespace {

// Below this cadence difference (steps/s) source and style have no direction to move along.
constexpr double kMinCadenceGap = 0.05;
// Clip lengths are cm (the bandai data's unit); jerk is shown in m/s^3 to keep it readable.
constexpr double kCmPerM = 100;

// A clip as read, and on the model's skeleton at its frame rate (cm, +Y up), where cadence,
// feet and jerk are measured through the rig's roles whatever the file's rig.
struct Loaded {
  Clip clip, canonical;
  double cm_per_unit = 1;
};

Loaded LoadForModel(const Model& model, const std::string& path, const RigOptions& rig) {
  Loaded loaded;
  loaded.clip = LoadClipOrExit(path);
  const RigBinding binding = BindRigOrExit(model, loaded.clip, path, rig);
  if (binding.retargeted) loaded.cm_per_unit = binding.user.rig.cm_per_unit;
  loaded.canonical = ToModelRig(binding, loaded.clip);
  if (!SameFrameRate(loaded.canonical.frame_rate, model.layout.frame_rate))
    loaded.canonical = Resample(loaded.canonical, model.layout.frame_rate);
  return loaded;
}

struct Row {
  const char* name;
  std::string file;
  QualityReport report;
};

// How far the output's cadence went from the source's toward the style's, in percent; none
// when source and style walk at (nearly) the same cadence.
std::optional<double> CadenceMovedPercent(double source, double style, double out) {
  if (std::abs(source - style) <= kMinCadenceGap) return std::nullopt;
  return 100 * (source - out) / (source - style);
}

// out / source, none when the source's value is 0 (a ratio to nothing says nothing).
std::optional<double> Ratio(double out, double source) {
  if (source == 0) return std::nullopt;
  return out / source;
}

void PrintTable(const std::vector<Row>& rows) {
  std::printf("%-8s %18s %20s %22s %26s %7s\n", "clip", "cadence (steps/s)", "foot skating (cm/s)",
              "mean jerk (m/s^3)", "bone-length err vs src (cm)", "finite");
  for (const Row& r : rows)
    std::printf("%-8s %18.3f %20.2f %22.2f %26.4f %7s\n", r.name, r.report.cadence, r.report.skating,
                r.report.jerk / kCmPerM, r.report.bone_length_error, r.report.finite ? "yes" : "no");
}

void PrintRatio(const char* what, std::optional<double> ratio) {
  if (ratio) std::printf("%s ratio out/source: %.3f\n", what, *ratio);
  else std::printf("%s ratio out/source: n/a: the source's %s is 0\n", what, what);
}

void PrintSummary(const QualityReport& out, const QualityReport& source, const QualityReport& style) {
  if (auto moved = CadenceMovedPercent(source.cadence, style.cadence, out.cadence))
    std::printf("cadence moved %.1f%% of the way from source to style\n", *moved + 0.0);  // no "-0.0"
  else
    std::printf("cadence moved n/a: source and style share a cadence\n");
  PrintRatio("skating", Ratio(out.skating, source.skating));
  PrintRatio("jerk", Ratio(out.jerk, source.jerk));
}

nlohmann::json OptionalJson(std::optional<double> value) { return value ? nlohmann::json(*value) : nlohmann::json(); }

void PrintJson(const std::vector<Row>& rows) {
  nlohmann::json j;
  j["units"] = {{"cadence", "steps/s"}, {"skating", "cm/s"}, {"jerk", "m/s^3"}, {"bone_length_error", "cm"}};
  for (const Row& r : rows)
    j[r.name] = {{"file", r.file},
                 {"cadence", r.report.cadence},
                 {"skating", r.report.skating},
                 {"jerk", r.report.jerk / kCmPerM},
                 {"bone_length_error", r.report.bone_length_error},
                 {"finite", r.report.finite}};
  const QualityReport &out = rows[0].report, &source = rows[1].report, &style = rows[2].report;
  j["cadence_moved_percent"] = OptionalJson(CadenceMovedPercent(source.cadence, style.cadence, out.cadence));
  j["skating_ratio"] = OptionalJson(Ratio(out.skating, source.skating));
  j["jerk_ratio"] = OptionalJson(Ratio(out.jerk, source.jerk));
  std::printf("%s\n", j.dump(2).c_str());
}

}  // namespace

void AddEvaluateCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("evaluate", "Quality of a converted clip (cadence, skating, jerk, bones) "
                                             "beside its source and style, on any humanoid rig");
  struct Args {
    std::string out, source, style, model;
    double contact_threshold = 2;
    bool json = false;
    RigArgs rig;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("OUT", args->out, "Converted BVH")->required()->check(CLI::ExistingFile);
  cmd->add_option("--source", args->source, "The BVH that was converted")->required()->check(CLI::ExistingFile);
  cmd->add_option("--style", args->style, "The style example BVH")->required()->check(CLI::ExistingFile);
  cmd->add_option("--model", args->model, "Model file (default: the bundled model)");
  cmd->add_option("--contact-threshold", args->contact_threshold,
                  "Height above its floor (cm) under which a foot counts as planted")
      ->capture_default_str();
  cmd->add_flag("--json", args->json, "Print one JSON object instead of the table");
  AddRigOptions(cmd, &args->rig);
  cmd->callback([args] {
    const Model model = LoadModelOrExit(args->model);
    const std::pair<const char*, std::string> inputs[] = {
        {"output", args->out}, {"source", args->source}, {"style", args->style}};
    const RigOptions rig = RigOptionsOrExit(args->rig);
    std::vector<Loaded> clips;
    for (const auto& [name, path] : inputs) clips.push_back(LoadForModel(model, path, rig));
    std::vector<Row> rows;
    for (std::size_t i = 0; i < clips.size(); ++i) {
      rows.push_back({inputs[i].first, inputs[i].second,
                      MeasureQuality(model.layout, clips[i].canonical, clips[1].canonical, args->contact_threshold)});
      // Bone lengths are judged against the source on the file's own rig: the converter must
      // keep the user's skeleton.
      if (clips[i].clip.num_joints() == clips[1].clip.num_joints())
        rows.back().report.bone_length_error = MaxBoneLengthError(clips[i].clip, clips[1].clip) * clips[i].cm_per_unit;
    }
    if (args->json) {
      PrintJson(rows);
    } else {
      PrintTable(rows);
      PrintSummary(rows[0].report, rows[1].report, rows[2].report);
    }
    if (!rows[0].report.finite) Fail(args->out + ": the output has non-finite values");
  });
}

}  // namespace motionstyle::cli
