#include "quality_report.h"

#include <cmath>
#include <utility>

#include "cli_support.h"
#include "motionstyle/model_rig.h"

namespace motionstyle::cli {
namespace {

// Below this cadence difference (steps/s) source and style have no direction to move along.
constexpr double kMinCadenceGap = 0.05;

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

}  // namespace motionstyle::cli
