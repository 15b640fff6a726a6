// motionstyle render: clips as rows of stick figures in an SVG, to compare timing by eye, and
// as an animated 3D viewer in one self-contained HTML page, with the quality report.
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "cli_support.h"
#include "commands.h"
#include "motionstyle/body_mask.h"
#include "motionstyle/durable_file.h"
#include "motionstyle/pose_strip.h"
#include "motionstyle/retarget.h"
#include "motionstyle/time_map.h"
#include "quality_report.h"
#include "viewer_page.h"

namespace motionstyle::cli {
namespace {


// A clip as read and as drawn (+Y up in centimetres when it has a rig, as it is otherwise).
struct LoadedClip {
  std::string path, label;
  Clip read, drawn;
  std::optional<Rig> rig;
};

// The row labels: --labels when given (one per clip), otherwise the file names.
std::vector<std::string> RowLabels(const std::vector<std::string>& files, const std::string& labels) {
  if (labels.empty()) {
    std::vector<std::string> names;
    for (const auto& f : files) names.push_back(std::filesystem::path(f).stem().string());
    return names;
  }
  std::vector<std::string> names = absl::StrSplit(labels, ',');
  if (names.size() != files.size())
    Fail("--labels has " + std::to_string(names.size()) + " labels for " + std::to_string(files.size()) + " clips");
  return names;
}

std::vector<LoadedClip> LoadClips(const std::vector<std::string>& paths, const std::vector<std::string>& labels,
                                  const RigOptions& rig_options) {
  std::vector<LoadedClip> clips;
  for (std::size_t i = 0; i < paths.size(); ++i) {
    LoadedClip loaded{paths[i], labels[i], LoadClipOrExit(paths[i]), {}, {}};
    // Every rig drawn +Y up in centimetres; a skeleton that is no humanoid as it is.
    if (auto rig = FindRig(loaded.read, rig_options); rig.ok()) loaded.rig = *std::move(rig);
    loaded.drawn = loaded.rig ? InCommonFrame(loaded.read, *loaded.rig) : loaded.read;
    clips.push_back(std::move(loaded));
  }
  return clips;
}

// The index of the clip `name` (a path naming the same file as one of the clips, or a
// label) stands for. Exits(1) naming `option` and the clips when it is none of them.
int ClipIndexOrExit(const std::vector<LoadedClip>& clips, const std::string& name, const std::string& option) {
  for (std::size_t i = 0; i < clips.size(); ++i) {
    std::error_code error;
    if (std::filesystem::equivalent(clips[i].path, name, error)) return static_cast<int>(i);
  }
  for (std::size_t i = 0; i < clips.size(); ++i)
    if (clips[i].label == name) return static_cast<int>(i);
  std::vector<std::string> known;
  for (const LoadedClip& c : clips) known.push_back(c.label + " (" + c.path + ")");
  Fail(option + " '" + name + "': expected one of the clips drawn, by path or label: " + absl::StrJoin(known, ", ") +
       "; list it among the CLIPS");
}

double Duration(const Clip& clip) { return clip.num_frames > 0 ? (clip.num_frames - 1) / clip.frame_rate : 0; }

// The source time (s) of every frame of `out`, from the time map at `path` as `stylize
// --time-map` writes it: the header, then one row "frame,output seconds,source seconds" per
// frame of `out`, in order. Exits(1) naming the file and line for a wrong header, a row that
// is not three numbers, frames out of order, output times that are not `out`'s frame times,
// source times outside `source`, or a row count other than `out`'s frame count.
std::vector<double> ReadTimeMapOrExit(const std::string& path, const LoadedClip& out, const LoadedClip& source) {
  std::ifstream in(path);
  if (!in) Fail(path + ": cannot read the time map: " + std::strerror(errno));
  std::string line;
  std::getline(in, line);
  if (absl::StripTrailingAsciiWhitespace(line) != kTimeMapHeader)
    Fail(path + ":1: expected the time map header '" + kTimeMapHeader +
         "' (as stylize --time-map writes it), got '" + line + "'");
  const double fps = out.read.frame_rate, source_end = Duration(source.read) + 1 / source.read.frame_rate;
  std::vector<double> source_seconds;
  for (int line_number = 2; std::getline(in, line); ++line_number) {
    const absl::string_view row = absl::StripAsciiWhitespace(line);
    if (row.empty()) continue;
    const std::string where = path + ":" + std::to_string(line_number) + ": ";
    std::vector<absl::string_view> cells = absl::StrSplit(row, ',');
    double frame, out_s, source_s;
    if (cells.size() != 3 || !absl::SimpleAtod(cells[0], &frame) || !absl::SimpleAtod(cells[1], &out_s) ||
        !absl::SimpleAtod(cells[2], &source_s))
      Fail(where + "expected three numbers (output frame, output seconds, source seconds), got '" + line + "'");
    const auto expected = static_cast<double>(source_seconds.size());
    if (frame != expected)
      Fail(where + "expected output frame " + absl::StrCat(expected) + " (rows in frame order from 0), got " +
           absl::StrCat(frame));
    if (!(std::abs(out_s - expected / fps) <= 0.5 / fps))
      Fail(where + "output time " + absl::StrCat(out_s) + " s is not frame " + absl::StrCat(expected) + " of " +
           out.path + " at " + absl::StrCat(fps) + " frames/s (" + absl::StrCat(expected / fps) +
           " s): the time map of a clip at another frame rate?");
    if (!(source_s >= 0 && source_s <= source_end))
      Fail(where + "source time " + absl::StrCat(source_s) + " s is outside the source " + source.path + " (0 to " +
           absl::StrCat(Duration(source.read)) + " s): the time map of another source?");
    source_seconds.push_back(source_s);
  }
  if (static_cast<int>(source_seconds.size()) != out.read.num_frames)
    Fail(path + ": expected " + std::to_string(out.read.num_frames) + " rows, one per frame of " + out.path + ", got " +
         std::to_string(source_seconds.size()) + ": the time map of another clip?");
  return source_seconds;
}

// The viewer's quality report (evaluate's measures, quality_report.h) of every clip, and for
// every clip but the source and style how it compares with them: {"units", "clips" (one
// per clip), "source", "style" (indices or null), "comparisons", "style_distance" (evaluate's
// StyleDistanceJson keyed by clip index, or null without `style_reference`)}. Bone-length
// errors and ratios need the source, cadence moved also the style; they are null without.
nlohmann::json QualityReportJson(const std::vector<LoadedClip>& clips, int source, int style, const Model& model,
                                 const RigOptions& rig, double contact_threshold,
                                 const std::vector<std::string>& style_reference,
                                 const std::vector<std::string>& neutral_reference) {
  std::vector<MeasurableClip> measurable;
  for (const LoadedClip& c : clips) measurable.push_back(MeasurableOrExit(model, c.read, c.path, rig));
  std::vector<QualityReport> reports;
  nlohmann::json report = {{"units", QualityUnitsJson()},
                           {"contact_threshold", contact_threshold},
                           {"source", source >= 0 ? nlohmann::json(source) : nlohmann::json()},
                           {"style", style >= 0 ? nlohmann::json(style) : nlohmann::json()},
                           {"clips", nlohmann::json::array()},
                           {"comparisons", nlohmann::json::array()},
                           {"style_distance", nullptr}};
  if (!style_reference.empty()) {
    if (source < 0 || style < 0) Fail("--style-reference needs --source and --style: the clips the distance is scaled by");
    std::vector<std::pair<std::string, const MeasurableClip*>> measured;
    std::vector<std::string> indices;
    for (std::size_t i = 0; i < clips.size(); ++i) {
      measured.emplace_back(clips[i].path, &measurable[i]);
      indices.push_back(std::to_string(i));
    }
    report["style_distance"] = StyleDistanceJson(
        MeasureStyleDistanceOrExit(model, style_reference, neutral_reference, measured, style, source, rig), indices);
  } else if (!neutral_reference.empty()) {
    Fail("--neutral-reference needs --style-reference (the real clips of the style)");
  }
  for (std::size_t i = 0; i < clips.size(); ++i) {
    reports.push_back(MeasureAgainstSource(model, measurable[i], measurable[source >= 0 ? source : i], contact_threshold));
    nlohmann::json row = QualityJson(reports.back());
    if (source < 0) row["bone_length_error"] = nullptr;
    report["clips"].push_back(row);
  }
  if (source < 0) return report;
  const QualityReport& from = reports[source];
  for (int i = 0; i < static_cast<int>(clips.size()); ++i) {
    if (i == source || i == style) continue;
    std::optional<double> moved;
    if (style >= 0) moved = CadenceMovedPercent(from.cadence, reports[style].cadence, reports[i].cadence);
    report["comparisons"].push_back({{"clip", i},
                                     {"cadence_moved_percent", OptionalJson(moved)},
                                     {"skating_ratio", OptionalJson(Ratio(reports[i].skating, from.skating))},
                                     {"jerk_ratio", OptionalJson(Ratio(reports[i].jerk, from.jerk))}});
  }
  return report;
}

struct HtmlArgs {
  std::string path, source, style, model, title;
  std::vector<std::string> time_maps;  // "CLIP=MAP.csv"
  std::vector<std::string> parts;      // "CLIP=PARTS"
  std::vector<std::string> style_reference, neutral_reference;  // as evaluate's
  bool no_report = false;
  double contact_threshold = 2;
};

void WriteViewerOrExit(const std::vector<LoadedClip>& clips, const HtmlArgs& html, const RigOptions& rig) {
  const int source = html.source.empty() ? -1 : ClipIndexOrExit(clips, html.source, "--source");
  const int style = html.style.empty() ? -1 : ClipIndexOrExit(clips, html.style, "--style");
  if (source >= 0 && source == style) Fail("--source and --style name the same clip, " + clips[source].path);
  ViewerPage page;
  std::vector<std::string> labels, timed;
  for (const LoadedClip& c : clips) {
    ViewerClip drawn;
    drawn.label = c.label;
    drawn.file = c.path;
    drawn.clip = c.drawn;
    drawn.rig = c.rig;
    page.clips.push_back(std::move(drawn));
    labels.push_back(c.label);
  }
  for (const std::string& spec : html.parts) {
    const std::size_t eq = spec.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == spec.size())
      Fail("--parts: expected CLIP=PARTS (a clip among the CLIPS, by path or label, and the body parts its style was "
           "given, e.g. out.bvh=lower-body), got '" + spec + "'");
    const int i = ClipIndexOrExit(clips, spec.substr(0, eq), "--parts");
    if (!clips[i].rig) Fail("--parts " + spec + ": " + clips[i].path + " has no humanoid rig to find the parts on");
    auto mask = MakeBodyMask(clips[i].drawn.skeleton, *clips[i].rig, spec.substr(eq + 1));
    if (!mask.ok()) Fail("--parts " + spec + ": " + std::string(mask.status().message()));
    page.clips[i].parts = spec.substr(eq + 1);
    page.clips[i].style_weight.assign(clips[i].drawn.num_joints(), 1.0f);
    for (int j = 0; j < clips[i].drawn.num_joints(); ++j) page.clips[i].style_weight[j] = mask->at(j);
  }
  for (const std::string& spec : html.time_maps) {
    const std::size_t eq = spec.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == spec.size())
      Fail("--time-map: expected CLIP=MAP.csv (an output among the CLIPS, by path or label, and its time map), got '" +
           spec + "'");
    if (source < 0) Fail("--time-map " + spec + " needs --source: the clip whose times the map gives");
    const int out = ClipIndexOrExit(clips, spec.substr(0, eq), "--time-map");
    if (out == source) Fail("--time-map " + spec + ": that clip is the source itself");
    if (page.clips[out].time_map_source >= 0) Fail("--time-map: two time maps for " + clips[out].path);
    page.clips[out].source_seconds = ReadTimeMapOrExit(spec.substr(eq + 1), clips[out], clips[source]);
    page.clips[out].time_map_source = source;
    timed.push_back(clips[out].label + " -> " + clips[source].label);
  }
  if (!html.no_report)
    page.report = QualityReportJson(clips, source, style, LoadModelOrExit(html.model), rig, html.contact_threshold,
                                    html.style_reference, html.neutral_reference);
  page.title = html.title.empty() ? "motionstyle: " + absl::StrJoin(labels, ", ") : html.title;
  if (absl::Status s = WriteFileDurably(html.path, RenderViewerHtml(page)); !s.ok()) Fail(std::string(s.message()));
  std::printf("%s: %zu clips in 3D, time maps: %s; %s\n", html.path.c_str(), clips.size(),
              timed.empty() ? "none" : absl::StrJoin(timed, ", ").c_str(),
              html.no_report ? "no quality report" : "with the quality report");
}

}  // namespace

void AddRenderCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "render", "Draw BVH clips, any rig +Y up in cm: rows of stick figures over time (SVG, --out) and/or an "
                "animated 3D viewer with the quality report in one self-contained HTML file (--html)");
  struct Args {
    std::vector<std::string> clips;
    std::string out, labels;
    PoseStripOptions options;
    HtmlArgs html;
    RigArgs rig;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("CLIPS", args->clips, "BVH files, one row (SVG) or figure (HTML) each, in this order")
      ->required()->check(CLI::ExistingFile);
  cmd->add_option("--out", args->out, "Output SVG pose strip (for documents)");
  auto* html = cmd->add_option("--html", args->html.path, "Output HTML viewer (opens from disk, needs nothing else)");
  cmd->add_option("--labels", args->labels, "Comma-separated labels, one per clip (default: file names)");
  cmd->add_option("--every", args->options.every, "SVG: frames (of the first clip) between poses")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--frames", args->options.max_frames, "SVG: frames (of the first clip) covered")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--source", args->html.source,
                  "HTML: which of the CLIPS (path or label) is the source the others were converted from");
  cmd->add_option("--style", args->html.style, "HTML: which of the CLIPS (path or label) is the style example");
  cmd->add_option("--time-map", args->html.time_maps,
                  "HTML: CLIP=MAP.csv, an output among the CLIPS (path or label) and its time map "
                  "(stylize --time-map): the source shows the frame each output frame came from; repeatable");
  cmd->add_option("--parts", args->html.parts,
                  "HTML: CLIP=PARTS, a clip among the CLIPS (path or label) and the body parts its style was given "
                  "(stylize --parts): the bones outside them are drawn faded; repeatable");
  cmd->add_flag("--no-report", args->html.no_report,
                "HTML: no quality report (no model needed; for clips that are not humanoids)");
  cmd->add_option("--contact-threshold", args->html.contact_threshold,
                  "HTML report: height above its floor (cm) under which a foot counts as planted")
      ->capture_default_str();
  cmd->add_option("--model", args->html.model, "HTML report: model file (default: the bundled model)");
  cmd->add_option("--title", args->html.title, "HTML: page title (default: the labels)");
  cmd->add_option("--style-reference", args->html.style_reference,
                  "HTML report: real clips of the target style for the style distance, as evaluate takes them "
                  "(files, folders, quoted patterns); needs --source and --style")
      ->expected(1, -1);
  cmd->add_option("--neutral-reference", args->html.neutral_reference,
                  "HTML report: unstylised clips that place 1 on the style distance's scale (default: the --source)")
      ->expected(1, -1);
  for (const char* name : {"--source", "--style", "--time-map", "--parts", "--no-report", "--contact-threshold", "--model", "--title",
                           "--style-reference", "--neutral-reference"})
    cmd->get_option(name)->needs(html);
  AddRigOptions(cmd, &args->rig);
  cmd->callback([args] {
    if (args->out.empty() && args->html.path.empty()) Fail("render: give --out STRIP.svg, --html VIEWER.html or both");
    const RigOptions rig = RigOptionsOrExit(args->rig);
    const std::vector<LoadedClip> clips = LoadClips(args->clips, RowLabels(args->clips, args->labels), rig);
    if (!args->out.empty()) {
      std::vector<PoseStripRow> rows;
      for (const LoadedClip& c : clips) rows.push_back({c.label, c.drawn});
      if (absl::Status s = WriteFileDurably(args->out, RenderPoseStripSvg(rows, args->options)); !s.ok())
        Fail(std::string(s.message()));
      std::printf("%s: %zu rows, a pose every %d frames over %d frames\n", args->out.c_str(), rows.size(),
                  args->options.every, args->options.max_frames);
    }
    if (!args->html.path.empty()) WriteViewerOrExit(clips, args->html, rig);
  });
}

}  // namespace motionstyle::cli
