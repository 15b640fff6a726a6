// The style converter's one core: frames go in one (or a few) at a time and stylised frames
// come out as soon as the algorithm allows, each with the source time it shows. Strength,
// blend weights and transitions can change mid-stream. No gRPC here: the server is a thin
// layer over this class, and the offline Stylize (stylizer.h) is this class run over a whole
// clip (`StreamOptions::whole_clip`), so the two cannot drift apart.
//
// What a live stream does that the whole clip does not need, and why:
// - Source statistics. Offline whitens with the whole clip's statistics, which a stream does
//   not have yet. A stream starts from a prior (the statistics of a clip the caller registered
//   beforehand, else of a neutral walk, else the first style's) and moves to its own running
//   estimate: mean and covariance are the prior counted as `prior_frames` frames plus every
//   frame seen so far, decomposed again once the frames since are 5 % of that weight (every
//   patch at first, rarely in a long stream). Given the source's statistics in advance
//   (`known_source`) a stream gives the offline result to float precision, for any message
//   size (tests/stream_stylizer_test.cc).
// - Elastic timing changes the output's duration; in an endless stream that drift would grow
//   without bound, so the accumulated warp (output time - source time) is capped at
//   `max_warp_seconds`: candidates that would pass it are not considered. Offline has no cap.
// - The foot clean-up reads contacts within a lookahead of its own (`foot_lookahead_frames`
//   of output): a contact longer than that is anchored nearer its start than offline, which
//   reads whole contacts.
// - A low-latency mode trades quality for a lookahead <= 23 frames (15 without the foot
//   clean-up; 55 and 48 by default): 8-frame patches with
//   lengths {6, 8, 10} (banks of other patch lengths are re-cut for the stream, ~0.7 MB per
//   10 s style), no seam search (each patch cross-fades from the continuation of the
//   previous match in the style clip instead, which needs no future frames), and the encoder
//   and decoder see at most 2 future frames (the rest are the last known frame repeated).
// - The content term is a trailing (causal) moving average and the smoothing reaches one
//   standard deviation: every frame of reach is a frame of lookahead. A whole clip centres
//   the average and smooths over three.
// A source known to have no gait (no clear cadence: a standing gesture) keeps its own timing.
#pragma once

#include <memory>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "motionstyle/clip.h"
#include "motionstyle/curve.h"
#include "motionstyle/latent_statistics.h"
#include "motionstyle/model.h"
#include "motionstyle/style_bank.h"
#include "motionstyle/stylizer.h"

namespace motionstyle {

// The largest StreamOptions::max_warp_seconds: what a stream keeps of its past (and so its
// memory) grows with it.
inline constexpr double kMaxWarpSeconds = 60;

// What the converter whitens with when the source is known in advance: the statistics of a
// whole clip (SourceStatisticsOf), or what `whole_clip` reads at Finish.
struct SourceStatistics {
  LatentStatistics whitening;          // of the clip's latents
  Eigen::RowVectorXf symmetric_mean;   // mean of the clip's and its mirror's mean latents
  double cadence = 0;                  // gait.h Cadence of the clip; 0: no clear gait
};

// The whole clip's statistics, as a whole-clip converter reads them (its mirror's mean from
// every 4th frame). INVALID_ARGUMENT for a clip the model cannot read.
absl::StatusOr<SourceStatistics> SourceStatisticsOf(const Model& model, const Clip& clip);

// The converter's options (stylizer.h ConverterOptions) and a stream's own. In a stream the
// smoothing's reach counts in the lookahead, and low-latency mode ignores stretch_range
// (lengths {6, 8, 10}); RootMode::kStyleStride needs `whole_clip` (the style's stride can run
// ahead of the frames a stream has).
struct StreamOptions : ConverterOptions {
  bool low_latency = false;
  double max_warp_seconds = 2.0;           // cap on |output time - source time|, (0, kMaxWarpSeconds]
  // Source statistics prior: a bank whose statistics stand for the source until the
  // stream's own estimate takes over (nullptr: `neutral_prior`'s), and its weight in frames.
  // Its cadence is taken as the source's too.
  const StyleBank* source_prior = nullptr;
  // Without a source prior: a bank of motion in general (a normal walk, not the source) whose
  // clip statistics stand in for the source's, weighted as prior_frames; its cadence is not
  // used. nullptr: the first style's statistics (with its mirror), which whiten the source as
  // if it already moved like the style and cost much of the style (bench/RESULTS.md, "Style
  // distance"). The server passes its --neutral-prior clip (DefaultNeutralPriorPath()).
  const StyleBank* neutral_prior = nullptr;
  double prior_frames = 90;
  double strength = 1;                     // initial strength, [0, 1]
  // The foot clean-up in a stream (clean_up_feet, feet: the offline converter's code and
  // options, foot_contact_cleanup.h FootCleaner): each output frame waits
  // for `foot_lookahead_frames` later ones (at least FootCleaner::MinLookahead, 6 frames with
  // the default options), and the contacts are read within them. Longer waits anchor long
  // contacts as offline does but change little (bench/RESULTS.md). Low-latency mode waits
  // the minimum and smooths no correction.
  int foot_lookahead_frames = 6;
  // The source's statistics known in advance: whitening, symmetric mean and cadence are these
  // from the first frame on (no prior, no running estimate). Must outlive the stylizer.
  const SourceStatistics* known_source = nullptr;
  // Offline, what Stylize runs: nothing is final before Finish, which reads the source's
  // statistics from the whole clip (as SourceStatisticsOf); the warp is not capped
  // (max_warp_seconds is not read), the content average is centred, the smoothing reaches
  // three standard deviations and the foot clean-up reads whole contacts.
  bool whole_clip = false;
};

// One output frame: the pose on the model's skeleton (local rotations and translations,
// num_joints each) and the source time it shows (seconds from the stream's first frame).
struct StreamFrame {
  std::vector<Quat> rotations;
  std::vector<Vec3> translations;
  double source_time = 0;
  double strength = 1;  // the strength it was made at (the foot clean-up's weight)
};

class StreamStylizer {
 public:
  // The styles and their initial weights (non-negative, not all zero). The banks must
  // outlive the stylizer. INVALID_ARGUMENT for what CheckStylizeRequest refuses.
  static absl::StatusOr<std::unique_ptr<StreamStylizer>> Create(const Model& model,
                                                                std::vector<const StyleBank*> styles,
                                                                std::vector<double> weights,
                                                                const StreamOptions& options);
  // The same with each style's weight and the strength as curves over source time (seconds),
  // as Stylize takes them; `options.strength` is not read.
  static absl::StatusOr<std::unique_ptr<StreamStylizer>> Create(const Model& model,
                                                                const std::vector<WeightedStyle>& styles,
                                                                const Curve& strength, const StreamOptions& options);
  ~StreamStylizer();

  // Appends source frames (a clip on the model's skeleton at the model's frame rate; its
  // frames follow the previous call's) and appends to *out every output frame that is now
  // final. INVALID_ARGUMENT for a wrong skeleton, frame rate or a non-finite value; the
  // stream is unchanged then.
  absl::Status Push(const Clip& frames, std::vector<StreamFrame>* out);

  // The source ended: every remaining output frame.
  void Finish(std::vector<StreamFrame>* out);

  // Mid-stream control, taking effect from the next source frame pushed, ramping linearly
  // over `over_seconds` of source time (0: at once).
  absl::Status SetStrength(double strength, double over_seconds);
  // New blend weights, one per style of Create plus any added with AddStyle.
  absl::Status SetWeights(const std::vector<double>& weights, double over_seconds);
  // New body masks, one per style, ramping from the current ones (each joint's weight and the
  // legs' share of the gait move linearly: "upper body only" to "whole body"). Only for a
  // stream opened with masks (any style given one, even whole-body): FAILED_PRECONDITION
  // otherwise; INVALID_ARGUMENT for a wrong count.
  absl::Status SetMasks(const std::vector<BodyMask>& masks, double over_seconds);
  // Adds a style with weight 0 (then SetWeights moves to it); returns its index.
  int AddStyle(const StyleBank* bank);

  // Source frames an output frame may wait for beyond the one it shows, for these options:
  // the encoder's reach, the longest elastic window, the seam patch that needs the next
  // patch's choice, the decoder's and smoothing's reach.
  int Lookahead() const;
  static int Lookahead(const Model& model, const StreamOptions& options);

  // Bytes this stream holds (history windows, patch state, scratch, a low-latency stream's
  // re-cut banks less the search product they share with the banks given); bounded whatever
  // the stream's length.
  std::size_t MemoryBytes() const;

  long frames_in() const;
  long frames_out() const;

  struct State;  // defined in stream_stylizer.cc only

 private:
  explicit StreamStylizer(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

}  // namespace motionstyle
