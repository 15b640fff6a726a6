// A clean-up pass for foot sliding, which the style converter does not prevent (METHOD.md,
// known limits): the autoencoder blurs the stance, and swapped steps move at the source's
// speed. Contacts are read on the clip itself; during each, the foot is pulled toward where
// it landed (the middle of the contact's first min_contact_frames frames: a real foot stays
// where it lands, and the anchor is known as soon as the contact is, so a stream anchors
// where offline does) with two-bone IK on the leg, the pull fading in before
// the contact and out after it (smoothsteps), so the leg never snaps. Only the hip and knee
// rotations change (the ankle keeps its world orientation), so bone lengths stay exact. The
// knee stays a hinge: it turns about its own flexion axis (the axis of the layout's mean
// knee rotation, FeatureLayout::reference) and the hip takes the rest; a layout without one
// (identity references) bends the knee in the plane of the leg and the walking direction.
#pragma once

#include <memory>
#include <vector>

#include "motionstyle/clip.h"
#include "motionstyle/feature_layout.h"

namespace motionstyle {

struct FootCleanupOptions {
  double contact_threshold = 2.0;  // height above the foot's floor that counts as contact
  // Pull during a contact: 1 pins the foot; less leaves part of the slide. Full pinning
  // overshoots (real feet roll and pivot: real walks "skate" about 20 cm/s by this measure)
  // and costs the smoothness, so the default pulls 70 % of the way: on bench/style_quality's
  // 120 real pairs offline lands at 1.09x real skating, the stream at 1.40x (0.8 gives 0.94x
  // and 1.28x, 1.0 0.65x and 1.04x, at +3 % and +8 % jerk).
  double strength = 0.7;
  int min_contact_frames = 3;      // shorter touches are left alone
  // Largest correction (clip units, cm for the bundled data). A foot that glides far along
  // the floor would otherwise have the leg yanked back toward an anchor it left long ago.
  double max_correction = 10.0;
  int ramp_frames = 3;  // frames before a contact over which the pull fades in (a stream waits for them)
  // Frames after a contact over which the pull fades out: a foot that slid far from where it
  // landed is let go over more frames than it is taken (3 left 1.15x real skating and 1.06x
  // jerk offline, against 1.09x and 1.03x); a stream knows a contact's end by then, so this
  // costs no lookahead.
  int release_frames = 6;
  // Gaussian smoothing of the correction over time (standard deviation in frames; 0 = off):
  // softens the pull's onset where a foot lands far from its anchor.
  double smoothing_frames = 0;
};

// `clip` with its feet (gait.h FindFeet) pinned during contacts. Clips on the layout's
// skeleton (names; any proportions). `weight`, when not empty, scales the pull per frame
// (one value per frame: the converter passes its strength, so strength 0 is left alone). A
// skeleton without two-bone legs below the trajectory joint is returned unchanged.
// This is FootCleaner (below) run over the whole clip: every contact is seen whole.
Clip CleanUpFootContacts(const FeatureLayout& layout, const Clip& clip, const FootCleanupOptions& options,
                         const std::vector<double>& weight = {});

// One frame's pose on the layout's skeleton: local rotations and translations, a value per joint.
struct FramePose {
  std::vector<Quat> rotations;
  std::vector<Vec3> translations;
};

// The same clean-up for frames that arrive one at a time (the stream converter's output).
// A frame is final once `lookahead` later frames have arrived (or at Finish); the contacts
// are read then, from the frames held:
// - a foot's floor is the 2nd-percentile height of the frames held: those not yet final and
//   up to `kFloorHistoryFrames` final ones before them (offline: the whole clip);
// - a contact's anchor is offline's (where the foot landed), known once its first
//   min_contact_frames frames are: MinLookahead waits for them.
// With kWholeClip nothing is final before Finish, and the result is CleanUpFootContacts's.
// Memory is bounded by the lookahead and the floor history, whatever the stream's length.
class FootCleaner {
 public:
  static constexpr int kWholeClip = -1;
  static constexpr int kFloorHistoryFrames = 300;
  // The smallest lookahead accepted: a contact must be known for min_contact_frames before
  // its fade-in starts (smaller values are raised to it).
  static int MinLookahead(const FootCleanupOptions& options);

  FootCleaner(const FeatureLayout& layout, const FootCleanupOptions& options, int lookahead);
  ~FootCleaner();
  FootCleaner(FootCleaner&&) noexcept;
  FootCleaner& operator=(FootCleaner&&) noexcept;

  // Appends the next frame (`weight` scales its pull, as in CleanUpFootContacts) and appends
  // to *out every frame now final, in order: one out per frame in, `lookahead` behind.
  void Push(FramePose pose, double weight, std::vector<FramePose>* out);
  // Every frame still held.
  void Finish(std::vector<FramePose>* out);

  int lookahead() const;  // kWholeClip or at least MinLookahead
  std::size_t MemoryBytes() const;

  struct State;  // defined in foot_contact_cleanup.cc only

 private:
  std::unique_ptr<State> state_;
};

}  // namespace motionstyle
