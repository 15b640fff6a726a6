// The style converter: a source clip in, the same motion in the manner and timing of one or
// more style banks out (METHOD.md), with strength, transitions and blends.
//
// Pipeline: source -> features -> latents -> whiten with the source's own statistics ->
// per style: elastic patch search and swap, seams cross-faded, colour with the style ->
// all styles and the source mixed on one time base -> decode -> features -> clip.
//
// One time base for everything. Each style's elastic search gives its own time map (output
// frame -> source time). Mixing happens in *source* time: at source time s each style
// contributes its stylised latent at the output frame that maps to s, and the output's
// playback rate at s (output frames per source frame) is the same mix of the styles' rates,
// with strength pulling it toward 1 (the source's own timing). The output's frames are then
// taken uniformly along the integral of that rate. So a transition from style A to style B,
// or from the source to a style, changes tempo gradually, the output stays continuous, and
// strength 0 is the source frame for frame.
//
// One implementation: Stylize runs the converter's core (stream_stylizer.h, the stream's own
// code) over the whole clip, with the whole clip's statistics, then cleans the feet on the
// source's proportions.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "motionstyle/body_mask.h"
#include "motionstyle/clip.h"
#include "motionstyle/curve.h"
#include "motionstyle/foot_contact_cleanup.h"
#include "motionstyle/model.h"
#include "motionstyle/style_bank.h"

namespace motionstyle {

// Where the output's root travels.
enum class RootMode {
  // On the source's path at the warped source time: where gameplay put it, at the output's
  // timing (the method's choice).
  kSourceTime,
  // Along the source's path, but advancing at the style's own speed over ground (the
  // speed of the style frames used), so the stride and the root agree and feet slide less;
  // the root arrives at the path's points at different times than the source did. Cut at the
  // end of the source path.
  kStyleStride,
};

// What the converter does, the same offline and in a stream (StreamOptions adds what a live
// stream needs, StylizeOptions the strength curve), so the two are set in one place.
struct ConverterOptions {
  bool elastic = true;               // false: the rigid method (no stretching)
  double stretch_range = 0.25;       // candidates within +-25 % of the patch length
  double stretch_step_seconds = 2.0 / 30;  // 2 frames at 30 frames/s
  // Weight of the tempo prior (elastic_patch_matcher.h), with the target rate taken from the
  // style's and source's cadences (gait.h); 0 is the plain greedy search. No prior is used
  // when either clip has no clear gait.
  double tempo_weight = 2.0;
  // Add the source's slow latent component back after colouring: a moving average of
  // `content_window_seconds` of the source's latents, minus the mean of the source's and its
  // mirror's latent means. Colouring with a straight walk's covariance squashes the latent
  // directions a turn lives in; this restores the turn (and any lasting left/right lean)
  // while the style's own symmetric posture is kept.
  bool keep_content = true;
  double content_window_seconds = 1.0;
  // While the root turns (its heading changing by 0.2 rad/s and more over half a second
  // either side; a stream reads the last second), the window shortens toward this, fully at
  // 0.5 rad/s: a turn is slow content a straight style clip does not have, and the shorter
  // average follows it closer. Straight walking keeps content_window_seconds.
  double turn_content_window_seconds = 0.6;
  // Gestures the style clip has nothing like (arm_reach.h): where a hand of the source is
  // farther than `gesture_near` arm lengths from every hand of the style clip (and its
  // mirror), that arm moves toward the source's own rotations, fully beyond `gesture_far`, by
  // the style's share of it; and while a gesture lasts the output keeps the source's timing,
  // root height and stride (a wave keeps its period, the style's steps do not warp it). A
  // walk's hands against a walking style stay within `gesture_near` (bench/RESULTS.md).
  bool keep_gestures = true;
  double gesture_near = 0.4;
  double gesture_far = 0.75;
  // Standing, which a walking style clip has nothing like either: where the source's feet do
  // not step (their lead along the heading moves less than 10 cm over the half second before
  // a frame and the encoder's reach after it; fully stepping from 30 cm; walks move it
  // 65-140 cm: gait.h StandingOfLeadRange) and the style frames used step (a style clip that
  // stands holds its legs in the style already: StyleBank::standing), the pelvis and the
  // legs keep the source's motion plus the style's stance (the style clip's mean posture less
  // the model's: StyleBank::mean_pose), with the source's root height; the spine makes up
  // for the pelvis so the chest, arms and head stay the style's. A standing source's feet
  // stay planted instead of walking on the spot, and a walk's first and last standing frames
  // too (bench/RESULTS.md).
  bool keep_standing = true;
  // Gaussian smoothing of the decoded rotations over time (standard deviation in frames),
  // weighted by the strength. The decoder adds jitter; 0 turns it off.
  double smoothing_frames = 1.0;
  RootMode root = RootMode::kSourceTime;
  // Foot-contact clean-up of the result (foot_contact_cleanup.h), weighted by the strength.
  bool clean_up_feet = true;
  FootCleanupOptions feet;
};

struct StylizeOptions : ConverterOptions {
  Curve strength = Curve::Constant(1);  // 0 = the source's reconstruction, 1 = full style
};

// Which of the source's frames a style is for. A walking style clip has no standing in it, so
// a style can be given as two clips: its walk for the frames where the source steps and a
// standing take of the same style for those where it stands (bench/RESULTS.md, issue 11).
enum class Stance {
  kAny,       // every frame (the default)
  kStepping,  // weight times (1 - standing)
  // Weight times standing. Its legs are the standing term's (ConverterOptions::keep_standing):
  // the source's own leg motion, feet planted, with the take's posture (its mean less the
  // source's standing posture so far, where a walking style's is its mean less the model's);
  // its patches give the rest of the body. Its own patches' legs would slide (bench/RESULTS.md).
  kStanding,
};
// "any", "stepping", "standing"; ParseStance reads them back (INVALID_ARGUMENT naming the three).
const char* StanceName(Stance stance);
absl::StatusOr<Stance> ParseStance(const std::string& name);

// One style of a mix, with its weight over source time (seconds). Weights are normalised to
// sum to one at every time.
struct WeightedStyle {
  WeightedStyle() = default;
  WeightedStyle(const StyleBank* bank, Curve weight = Curve::Constant(1), BodyMask mask = {},
                Stance stance = Stance::kAny)
      : bank(bank), weight(std::move(weight)), mask(std::move(mask)), stance(stance) {}

  const StyleBank* bank = nullptr;
  Curve weight = Curve::Constant(1);
  // The joints it applies to (body_mask.h; default the whole body). With any mask given in a
  // request (even whole-body) each style is decoded on its own and the styles are combined per
  // joint; joints outside every mask are the source's reconstruction at the output's source
  // time (the reconstruction, not the original rotations, so that strength 0 and a mask of
  // nothing agree, and the seam joins two decoder outputs).
  BodyMask mask;
  // With kStepping or kStanding the weight is gated, per source frame, by how much the source
  // stands there (gait.h StandingOfLeadRange: 0 while its feet step, 1 where they have not
  // moved along the heading for half a second), then normalised with the others'. Where every
  // gated weight is 0 (a source that stands given only a stepping style) the ungated weights
  // are used, so a frame always has a style. The gesture term reads the gated weights too. A
  // model whose feet gait.h cannot find reads every frame as stepping.
  Stance stance = Stance::kAny;
};

struct StylizedClip {
  Clip clip;  // on the source's skeleton and at its frame rate
  // Per frame of `clip`: the source time it shows, in seconds from the source's first frame.
  std::vector<double> source_time;
  // Output duration over source duration (> 1: the output is slower than the source).
  double mean_stretch = 1;
};

// Checks the options and styles against the model: INVALID_ARGUMENT naming the option (a
// stretch range outside (0, 1), a non-positive step, a negative weight, weights that sum to
// zero, a strength outside [0, 1], a bank made with another model or patch length).
absl::Status CheckStylizeRequest(const Model& model, const std::vector<WeightedStyle>& styles,
                                 const StylizeOptions& options);

// Stylises `source` (any frame rate: converted at the model's, returned at its own; it must
// have the model's skeleton, and the error names the joints that differ).
absl::StatusOr<StylizedClip> Stylize(const Model& model, const Clip& source, const std::vector<WeightedStyle>& styles,
                                     const StylizeOptions& options);

}  // namespace motionstyle
