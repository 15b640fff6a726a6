// The quality report `evaluate` prints and the HTML viewer (`render --html`) shows: the
// measures of metrics.h for clips on any humanoid rig, and how far an output moved from its
// source toward its style. One computation for both commands.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "motionstyle/clip.h"
#include "motionstyle/metrics.h"
#include "motionstyle/model.h"
#include "motionstyle/rig.h"
#include "motionstyle/style_distance.h"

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

// The files named by `patterns` (`option`'s values, for errors): a file as it is, a folder
// as every .bvh below it (training_data.h's FindBvhFiles), a pattern with * ? or [ as the
// files it matches (glob(3), quoted so the shell leaves it alone); in that order, each file
// once. Exits(1) naming the value that matches nothing.
std::vector<std::string> ClipFilesOrExit(const std::vector<std::string>& patterns, const std::string& option);

// The style distance (style_distance.h) of some clips to real clips of the target style.
struct StyleDistanceReport {
  std::vector<std::string> reference_files;  // the real clips of the style it was measured against
  std::vector<std::string> left_out;         // given, but the style clip (the same file or the same motion)
  std::vector<std::string> neutral_files;    // the clips that place 1 (the source unless given)
  StyleReference reference;
  std::vector<double> raw;                         // per measured clip: the Fréchet distance
  std::vector<std::optional<double>> normalised;   // per measured clip: 0 real, 1 neutral; none: no scale
};

// `measured` (clips with their paths; the style clip and the source among them at `style`
// and `source`) against the real clips `reference_patterns` names, less the style clip, with
// the clips `neutral_patterns` names as the neutral set, or the source when it is empty.
// Every clip is read as evaluate reads its inputs (`rig`, MeasurableOrExit). Exits(1) with a
// message naming the file or the option: a pattern that matches nothing, fewer than 2
// reference clips once the style clip is left out, a clip shorter than MinimumStyleFrames.
StyleDistanceReport MeasureStyleDistanceOrExit(const Model& model, const std::vector<std::string>& reference_patterns,
                                               const std::vector<std::string>& neutral_patterns,
                                               const std::vector<std::pair<std::string, const MeasurableClip*>>& measured,
                                               int style, int source, const RigOptions& rig);

// The report as JSON: "measure", the sets (files, counts, windows, components), and per
// measured clip by `names` (same order as `measured`) the normalised and raw distance.
nlohmann::json StyleDistanceJson(const StyleDistanceReport& report, const std::vector<std::string>& names);

}  // namespace motionstyle::cli
