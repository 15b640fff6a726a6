// The quality report `evaluate` prints and the HTML viewer (`render --html`) shows: the
// measures of metrics.h for clips on any humanoid rig, and how far an output moved from its
// source toward its style. One computation for both commands.
#pragma once

#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "motionstyle/clip.h"
#include "motionstyle/metrics.h"
#include "motionstyle/model.h"
#include "motionstyle/rig.h"

namespace motionstyle::cli {

// Clip lengths are cm (the bandai data's unit); jerk is shown in m/s^3 to keep it readable.
inline constexpr double kCmPerM = 100;

// A clip as read, and on the model's skeleton at its frame rate (cm, +Y up), where cadence,
// feet and jerk are measured through the rig's roles whatever the file's rig.
struct MeasurableClip {
  Clip clip, canonical;
  double cm_per_unit = 1;  // of `clip`'s file, for its bone lengths
};

// `clip` (as LoadClipOrExit read it from `path`) bound to the model and brought onto its
// skeleton and frame rate. Exits(1) with the error, naming the file (e.g. not a humanoid).
MeasurableClip MeasurableOrExit(const Model& model, Clip clip, const std::string& path, const RigOptions& rig);

// Every field of QualityReport for `clip`, its contacts at `contact_threshold` cm. Bone
// lengths are judged against `source` on the file's own rig, in cm, when the two have the
// same joint count (the converter must keep the user's skeleton); otherwise on the model's
// skeleton.
QualityReport MeasureAgainstSource(const Model& model, const MeasurableClip& clip, const MeasurableClip& source,
                                   double contact_threshold);

// How far the output's cadence went from the source's toward the style's, in percent; none
// when source and style walk at (nearly) the same cadence (no direction to move along).
std::optional<double> CadenceMovedPercent(double source, double style, double out);

// out / source, none when the source's value is 0 (a ratio to nothing says nothing).
std::optional<double> Ratio(double out, double source);

// The units of QualityJson's fields: {"cadence": "steps/s", "skating": "cm/s", ...}.
nlohmann::json QualityUnitsJson();

// One clip's report as JSON in those units: cadence, skating, jerk (m/s^3),
// bone_length_error, finite.
nlohmann::json QualityJson(const QualityReport& report);

// An optional number as JSON: the value, or null.
nlohmann::json OptionalJson(std::optional<double> value);

}  // namespace motionstyle::cli
