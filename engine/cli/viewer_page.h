// The HTML viewer `render --html` writes: clips as animated 3D figures side by side on a
// floor grid (three.js, embedded), with play/pause, a time slider, speed, an orbit camera,
// outputs and their sources kept in step through time maps, and the quality report.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "motionstyle/clip.h"
#include "motionstyle/rig.h"

namespace motionstyle::cli {

// One clip as the viewer draws it.
struct ViewerClip {
  std::string label;       // above the figure and in the page's tables
  std::string file;        // the BVH it was read from
  Clip clip;               // +Y up, centimetres (InCommonFrame when it has a rig)
  std::optional<Rig> rig;  // its humanoid roles, when it has them
  // The time map: the clip (an index into ViewerPage::clips) whose frames this clip's come
  // from, and the source time in seconds each of its frames shows, one per frame; -1 and
  // empty when the clip has none.
  int time_map_source = -1;
  std::vector<double> source_seconds;
  // The body parts its style was given (render --parts), and each joint's share of the style
  // (body_mask.h); empty when none were given. Bones outside the parts are drawn faded.
  std::string parts;
  std::vector<float> style_weight;
};

struct ViewerPage {
  std::string title;
  std::vector<ViewerClip> clips;
  // The quality report as the page shows it (render_command.cc builds it): null for none.
  nlohmann::json report;
};

// A self-contained HTML document (starts with "<!DOCTYPE html>", loads nothing from the
// network) showing `page`. Each clip is drawn from its pelvis (the rig's, else
// FindTrajectoryJoint) down: one bone from every joint below the pelvis to its parent, and
// to each End Site; the links above the pelvis carry the root trajectory, not bones. Bones
// whose joint is a left role of the rig or below one are red, right ones blue, the rest
// grey (all grey without a rig); with body parts given, a bone fades toward light grey as
// its joint's share of the style goes to 0 (the source's motion there). The page places each clip in its own lane, turned so that
// it walks away from its first pelvis position along +Z, standing on its lowest point. A
// clip with a time map makes its source show, at each of its frames, the source frame
// nearest the mapped time (the page can switch that off). Page state for tests is
// window.motionstyleViewer (see viewer/viewer.html).
std::string RenderViewerHtml(const ViewerPage& page);

}  // namespace motionstyle::cli
