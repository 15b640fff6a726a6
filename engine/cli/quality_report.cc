#include "quality_report.h"

#include <glob.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <set>
#include <utility>

#include "cli_support.h"
#include "motionstyle/model_rig.h"
#include "motionstyle/training_data.h"

namespace motionstyle::cli {
namespace {

// Below this cadence difference (steps/s) source and style have no direction to move along.
constexpr double kMinCadenceGap = 0.05;

// The same motion on the model's skeleton, value for value (the style clip given twice).
bool SameMotion(const Clip& a, const Clip& b) {
  if (a.num_frames != b.num_frames || a.num_joints() != b.num_joints()) return false;
  for (std::size_t i = 0; i < a.rotations.size(); ++i)
    if (a.rotations[i].coeffs() != b.rotations[i].coeffs() || a.translations[i] != b.translations[i])
      return false;
  return true;
}

// Exits(1) naming `path` when `clip` is too short for the style distance.
void RequireStyleLengthOrExit(const MeasurableClip& clip, const std::string& path) {
  const double rate = clip.canonical.frame_rate;
  const int minimum = MinimumStyleFrames(rate);
  if (clip.canonical.num_frames >= minimum) return;
  char message[160];
  std::snprintf(message, sizeof message, "%.2f s of motion; the style distance needs at least %.2f s",
                clip.canonical.num_frames / rate, minimum / rate);
  Fail(path + ": " + message);
}

// The clip at `path` for the style distance (read as MeasurableOrExit), long enough.
MeasurableClip StyleDistanceClipOrExit(const Model& model, const std::string& path, const RigOptions& rig) {
  MeasurableClip clip = MeasurableOrExit(model, LoadClipOrExit(path), path, rig);
  RequireStyleLengthOrExit(clip, path);
  return clip;
}

}  // namespace

MeasurableClip MeasurableOrExit(const Model& model, Clip clip, const std::string& path, const RigOptions& rig) {
  MeasurableClip measurable;
  measurable.clip = std::move(clip);
  const RigBinding binding = BindRigOrExit(model, measurable.clip, path, rig);
  if (binding.retargeted) measurable.cm_per_unit = binding.user.rig.cm_per_unit;
  measurable.canonical = ToModelRig(binding, measurable.clip);
  if (!SameFrameRate(measurable.canonical.frame_rate, model.layout.frame_rate))
    measurable.canonical = Resample(measurable.canonical, model.layout.frame_rate);
  return measurable;
}

QualityReport MeasureAgainstSource(const Model& model, const MeasurableClip& clip, const MeasurableClip& source,
                                   double contact_threshold) {
  QualityReport report = MeasureQuality(model.layout, clip.canonical, source.canonical, contact_threshold);
  if (clip.clip.num_joints() == source.clip.num_joints())
    report.bone_length_error = MaxBoneLengthError(clip.clip, source.clip) * clip.cm_per_unit;
  return report;
}

std::optional<double> CadenceMovedPercent(double source, double style, double out) {
  if (std::abs(source - style) <= kMinCadenceGap) return std::nullopt;
  return 100 * (source - out) / (source - style);
}

std::optional<double> Ratio(double out, double source) {
  if (source == 0) return std::nullopt;
  return out / source;
}

nlohmann::json QualityUnitsJson() {
  return {{"cadence", "steps/s"}, {"skating", "cm/s"}, {"jerk", "m/s^3"}, {"bone_length_error", "cm"}};
}

nlohmann::json QualityJson(const QualityReport& report) {
  return {{"cadence", report.cadence},
          {"skating", report.skating},
          {"jerk", report.jerk / kCmPerM},
          {"bone_length_error", report.bone_length_error},
          {"finite", report.finite}};
}

nlohmann::json OptionalJson(std::optional<double> value) { return value ? nlohmann::json(*value) : nlohmann::json(); }

std::vector<std::string> ClipFilesOrExit(const std::vector<std::string>& patterns, const std::string& option) {
  std::vector<std::string> files;
  std::set<std::string> seen;
  auto add = [&](const std::string& file) {
    std::error_code ec;
    const std::string key = std::filesystem::weakly_canonical(file, ec).string();
    if (seen.insert(ec ? file : key).second) files.push_back(file);
  };
  for (const std::string& pattern : patterns) {
    std::error_code ec;
    if (pattern.find_first_of("*?[") != std::string::npos) {
      glob_t found{};
      const int result = glob(pattern.c_str(), 0, nullptr, &found);
      if (result == 0)
        for (std::size_t i = 0; i < found.gl_pathc; ++i) add(found.gl_pathv[i]);
      globfree(&found);
      if (result != 0) Fail(option + " '" + pattern + "': no file matches");
    } else if (std::filesystem::is_directory(pattern, ec)) {
      auto in_folder = FindBvhFiles({pattern});
      if (!in_folder.ok()) Fail(option + " " + std::string(in_folder.status().message()));
      for (const std::string& file : *in_folder) add(file);
    } else if (std::filesystem::is_regular_file(pattern, ec)) {
      add(pattern);
    } else {
      Fail(option + " '" + pattern + "': no such file or folder");
    }
  }
  return files;
}

StyleDistanceReport MeasureStyleDistanceOrExit(const Model& model, const std::vector<std::string>& reference_patterns,
                                               const std::vector<std::string>& neutral_patterns,
                                               const std::vector<std::pair<std::string, const MeasurableClip*>>& measured,
                                               int style, int source, const RigOptions& rig) {
  StyleDistanceReport report;
  const std::string& style_path = measured[style].first;
  for (const auto& [path, clip] : measured) RequireStyleLengthOrExit(*clip, path);
  std::vector<MeasurableClip> reference_clips, neutral_clips;
  for (const std::string& file : ClipFilesOrExit(reference_patterns, "--style-reference")) {
    std::error_code ec;
    if (std::filesystem::equivalent(file, style_path, ec)) {
      report.left_out.push_back(file);
      continue;
    }
    MeasurableClip clip = StyleDistanceClipOrExit(model, file, rig);
    if (SameMotion(clip.canonical, measured[style].second->canonical)) {
      report.left_out.push_back(file);
      continue;
    }
    reference_clips.push_back(std::move(clip));
    report.reference_files.push_back(file);
  }
  if (reference_clips.size() < 2)
    Fail("--style-reference: " + std::to_string(reference_clips.size()) + " real clip(s) of the style" +
         (report.left_out.empty() ? "" : " once the --style clip is left out") +
         "; the style distance needs at least 2 (each is measured against the others to place 0)");
  std::vector<const Clip*> style_set, neutral_set;
  for (const MeasurableClip& c : reference_clips) style_set.push_back(&c.canonical);
  if (neutral_patterns.empty()) {
    report.neutral_files.push_back(measured[source].first);
    neutral_set.push_back(&measured[source].second->canonical);
  } else {
    for (const std::string& file : ClipFilesOrExit(neutral_patterns, "--neutral-reference")) {
      neutral_clips.push_back(StyleDistanceClipOrExit(model, file, rig));
      report.neutral_files.push_back(file);
    }
    for (const MeasurableClip& c : neutral_clips) neutral_set.push_back(&c.canonical);
  }
  auto reference = BuildStyleReference(model.layout, style_set, neutral_set);
  if (!reference.ok()) Fail("style distance: " + std::string(reference.status().message()));
  report.reference = *std::move(reference);
  for (const auto& [path, clip] : measured) {
    auto distance = StyleFrechetDistance(model.layout, report.reference, clip->canonical);
    if (!distance.ok()) Fail(path + ": " + std::string(distance.status().message()));
    report.raw.push_back(*distance);
    report.normalised.push_back(NormalisedStyleDistance(report.reference, *distance));
  }
  return report;
}

nlohmann::json StyleDistanceJson(const StyleDistanceReport& report, const std::vector<std::string>& names) {
  const StyleReference& r = report.reference;
  nlohmann::json clips;
  for (std::size_t i = 0; i < names.size(); ++i)
    clips[names[i]] = {{"normalised", OptionalJson(report.normalised[i])}, {"frechet", report.raw[i]}};
  return {{"measure", "Frechet distance of Gaussian fits of root-relative pose windows (positions and velocities) "
                      "in PCA components; normalised: 0 = real clips of the style, 1 = the neutral clips"},
          {"window_seconds", r.options.window_seconds},
          {"components", r.basis.cols()},
          {"reference_files", report.reference_files},
          {"reference_windows", r.num_windows},
          {"left_out", report.left_out},
          {"neutral_files", report.neutral_files},
          {"real_frechet", r.real},
          {"neutral_frechet", r.neutral},
          {"clips", clips}};
}

}  // namespace motionstyle::cli
