// Pictures of motion for people: clips drawn as rows of stick figures over time (an SVG
// "pose strip"), so a converted walk can be compared with its source and style by eye.
#pragma once

#include <string>
#include <vector>

#include "motionstyle/clip.h"

namespace motionstyle {

// One row of the strip: a clip and the text written at the row's left.
struct PoseStripRow {
  std::string label;
  Clip clip;
};

struct PoseStripOptions {
  // Poses are sampled every `every` frames of the first row's clip, over its first
  // `max_frames` frames; other rows are sampled at the same times (their nearest frame), so
  // rows at other frame rates or tempos line up by time. Both must be positive.
  int every = 8;
  int max_frames = 200;
  // Height in pixels of the tallest pose; one scale for every row, so sizes compare.
  double pose_height_px = 160;
};

// A standalone SVG document (xmlns, viewBox; starts with "<svg") of `rows`, one row per
// clip, top to bottom. Each sampled pose is a stick figure, left to right at a fixed spacing:
// one <line> per bone (from each joint below the pelvis, FindTrajectoryJoint, to its parent;
// the links above the pelvis carry the root trajectory, not bones), its frame number and
// time ("f16 0.53s") in a <text class="time"> under it, the row's label in a
// <text class="label"> at its left. The view is from the side: horizontally along the clip's
// walking direction (pelvis displacement from the first to the last frame on the ground
// plane, +Z when that is under a tenth of the rest pose's height), vertically +Y, each pose
// centred on its own pelvis so only the body's motion shows, not its travel. Bones ending in
// a joint named as left ("_L", ".L", "_l", ".l" suffix or "Left"/"left" prefix) are red,
// right ones ("_R", ..., "Right") blue, the rest dark grey: a name rule, since the strip
// takes clips without a model or feature layout. Clips with no frames draw no poses.
std::string RenderPoseStripSvg(const std::vector<PoseStripRow>& rows, const PoseStripOptions& options);

}  // namespace motionstyle
