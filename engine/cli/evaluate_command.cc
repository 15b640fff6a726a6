// motionstyle evaluate: quality measures of a converted clip beside its source and style.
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

void PrintJson(const std::vector<Row>& rows) {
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
    std::vector<MeasurableClip> clips;
    for (const auto& [name, path] : inputs) clips.push_back(MeasurableOrExit(model, LoadClipOrExit(path), path, rig));
    std::vector<Row> rows;
    for (std::size_t i = 0; i < clips.size(); ++i)
      rows.push_back({inputs[i].first, inputs[i].second,
                      MeasureAgainstSource(model, clips[i], clips[1], args->contact_threshold)});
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
