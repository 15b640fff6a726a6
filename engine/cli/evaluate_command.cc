// motionstyle evaluate: quality measures of a converted clip beside its source and style, and
// with --style-reference its style distance to real clips of the style (style_distance.h).
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_support.h"
#include "commands.h"
#include "quality_report.h"

namespace motionstyle::cli {
namespace {

struct Row {
  const char* name;
  std::string file;
  QualityReport report;
};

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

std::string Normalised(std::optional<double> value) {
  char text[32];
  if (!value) return "n/a";
  std::snprintf(text, sizeof text, "%.2f", *value + 0.0);  // no "-0.00"
  return text;
}

void PrintStyleDistance(const std::vector<Row>& rows, const StyleDistanceReport& d) {
  const StyleReference& r = d.reference;
  std::printf("style distance (0 = real clips of the style, 1 = the neutral clips):");
  for (std::size_t i = 0; i < rows.size(); ++i)
    std::printf("%s %s %s", i ? "," : "", rows[i].name, Normalised(d.normalised[i]).c_str());
  std::printf("\n");
  if (!d.normalised[0])
    std::printf("  n/a: the neutral clips are no farther from the reference (%.2f) than its own clips are (%.2f)\n",
                r.neutral, r.real);
  std::printf("  against %zu real clips of the style (%d windows of %.1f s, %d components)", d.reference_files.size(),
              r.num_windows, r.options.window_seconds, static_cast<int>(r.basis.cols()));
  if (!d.left_out.empty()) {
    std::printf("; left out as the style clip:");
    for (const std::string& f : d.left_out) std::printf(" %s", f.c_str());
  }
  std::printf("\n  neutral: %s\n", d.neutral_files.size() == 1 && d.neutral_files[0] == rows[1].file
                                        ? "the source"
                                        : (std::to_string(d.neutral_files.size()) + " clips").c_str());
  std::printf("  Frechet distance: output %.2f; real clips %.2f (median, each to the others); neutral %.2f (mean)\n",
              d.raw[0], r.real, r.neutral);
}

void PrintJson(const std::vector<Row>& rows, const std::optional<StyleDistanceReport>& style_distance) {
  nlohmann::json j;
  j["units"] = QualityUnitsJson();
  for (const Row& r : rows) {
    j[r.name] = QualityJson(r.report);
    j[r.name]["file"] = r.file;
  }
  const QualityReport &out = rows[0].report, &source = rows[1].report, &style = rows[2].report;
  j["cadence_moved_percent"] = OptionalJson(CadenceMovedPercent(source.cadence, style.cadence, out.cadence));
  j["skating_ratio"] = OptionalJson(Ratio(out.skating, source.skating));
  j["jerk_ratio"] = OptionalJson(Ratio(out.jerk, source.jerk));
  j["style_distance"] = nullptr;  // without --style-reference
  if (style_distance) {
    std::vector<std::string> names;
    for (const Row& r : rows) names.push_back(r.name);
    j["style_distance"] = StyleDistanceJson(*style_distance, names);
  }
  std::printf("%s\n", j.dump(2).c_str());
}

}  // namespace

void AddEvaluateCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("evaluate", "Quality of a converted clip (cadence, skating, jerk, bones) "
                                             "beside its source and style, on any humanoid rig");
  struct Args {
    std::string out, source, style, model;
    std::vector<std::string> style_reference, neutral_reference;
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
  cmd->add_option("--style-reference", args->style_reference,
                  "Real clips of the target style for the style distance: files, folders (every .bvh below) or "
                  "quoted patterns ('data/walk_active_*.bvh'); the --style clip is left out (same file or same motion)")
      ->expected(1, -1);
  cmd->add_option("--neutral-reference", args->neutral_reference,
                  "Unstylised clips that place 1 on the style distance's scale (default: the --source)")
      ->expected(1, -1);
  cmd->add_flag("--json", args->json, "Print one JSON object instead of the table");
  AddRigOptions(cmd, &args->rig);
  cmd->callback([args] {
    const Model model = LoadModelOrExit(args->model);
    const std::pair<const char*, std::string> inputs[] = {
        {"output", args->out}, {"source", args->source}, {"style", args->style}};
    const RigOptions rig = RigOptionsOrExit(args->rig);
    std::vector<MeasurableClip> clips;
    for (const auto& [name, path] : inputs) clips.push_back(MeasurableOrExit(model, LoadClipOrExit(path), path, rig));
    std::vector<Row> rows;
    for (std::size_t i = 0; i < clips.size(); ++i)
      rows.push_back({inputs[i].first, inputs[i].second,
                      MeasureAgainstSource(model, clips[i], clips[1], args->contact_threshold)});
    if (!args->neutral_reference.empty() && args->style_reference.empty())
      Fail("--neutral-reference needs --style-reference (the real clips of the style)");
    std::optional<StyleDistanceReport> style_distance;
    if (!args->style_reference.empty()) {
      std::vector<std::pair<std::string, const MeasurableClip*>> measured;
      for (std::size_t i = 0; i < clips.size(); ++i) measured.emplace_back(inputs[i].second, &clips[i]);
      style_distance = MeasureStyleDistanceOrExit(model, args->style_reference, args->neutral_reference, measured,
                                                  /*style=*/2, /*source=*/1, rig);
    }
    if (args->json) {
      PrintJson(rows, style_distance);
    } else {
      PrintTable(rows);
      PrintSummary(rows[0].report, rows[1].report, rows[2].report);
      if (style_distance) PrintStyleDistance(rows, *style_distance);
    }
    if (!rows[0].report.finite) Fail(args->out + ": the output has non-finite values");
  });
}

}  // namespace motionstyle::cli
