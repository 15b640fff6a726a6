// Reading a gait from joint positions: which joints are the feet, when they are planted, and
// how many steps per second the clip takes. The style converter's tempo prior and the
// quality report both rest on these.
#pragma once

#include <vector>

#include "motionstyle/clip.h"
#include "motionstyle/feature_layout.h"

namespace motionstyle {

// The two joints that touch the floor: the lowest left/right mirror pair of the layout's
// reference pose (toes on the bandai skeleton, feet on the synthetic one). -1 when the skeleton has no
// mirrored pair.
struct FootJoints {
  int left = -1;
  int right = -1;
  bool ok() const { return left >= 0 && right >= 0; }
};
FootJoints FindFeet(const FeatureLayout& layout);

// Steps per second (two per gait cycle) of `clip`, from the autocorrelation of the feet's
// separation along the walking direction, refined to a fraction of a frame. 0 when the clip
// has no clear periodic gait (no cycle between 0.4 s and 3 s with an autocorrelation of at
// least 0.3), for example standing or waving, or when it is shorter than two cycles would be.
double Cadence(const FeatureLayout& layout, const Clip& clip);

// Cadence's signal, one value per frame of `clip`: how far the left foot leads the right
// along the walking direction (the trajectory joint's heading). Empty when `feet` is not ok.
// Frames can be read as they arrive (each value depends on its own frame only).
std::vector<double> FootLead(const FeatureLayout& layout, const FootJoints& feet, const Clip& clip);

// How much a frame stands (1: the feet do not step; 0: they step), from how far FootLead
// moves (its maximum less its minimum) over the frames around it: fully standing below 10,
// fully stepping from 30 (model units: cm on the bundled skeleton), a smoothstep between.
// Over the half second before a frame and the encoder's reach after it, dataset-1's standing
// gestures move it 0.1-5 cm, dataset-2's walks 65-140 cm (bench/RESULTS.md).
double StandingOfLeadRange(double range);

// Frames before (and, for a whole clip, after) a frame whose FootLead the standing rule reads:
// half a second at 30 frames/s.
constexpr int kStandingReachFrames = 15;

// StandingOfLeadRange of every frame of a whole clip's FootLead values, each read over the
// frames from kStandingReachFrames before it to as many after it (fewer at the ends).
std::vector<float> StandingOfLead(const std::vector<double>& lead);

// Cadence (as above) from FootLead's values of `count` consecutive frames at `frame_rate`.
double CadenceOfFootLead(const double* lead, int count, double frame_rate);

// Per frame and foot (frame-major, [left, right]): whether the foot is on the floor, that is
// within `threshold` (clip units) of that foot's floor: its 2nd-percentile height over the
// clip, which a single glitched frame cannot pull down.
std::vector<bool> FootContacts(const FeatureLayout& layout, const Clip& clip, double threshold);

}  // namespace motionstyle
