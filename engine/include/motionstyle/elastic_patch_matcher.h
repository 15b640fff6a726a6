// The elastic patch search of METHOD.md: cut a whitened source into patches whose source
// windows may be stretched or compressed, and pick for each the most similar style patch.
//
// Output time advances L frames per patch; patch k reads the source window
// [start_k, start_k + length_k), resampled to L frames, and the next patch starts where it
// ends. The chosen lengths are therefore a time warp of the source (the "time map").
#pragma once

#include <memory>
#include <vector>

#include "motionstyle/autoencoder.h"
#include "motionstyle/style_bank.h"

namespace motionstyle {

struct ElasticSearch {
  // Candidate source window lengths in frames; {L} alone is the rigid method.
  std::vector<int> lengths;
  // Tempo prior. Cosine similarity carries little tempo information (a slow and a fast step
  // look alike once resampled), so the greedy choice alone moves the cadence only part of
  // the way. When target_length > 0 each candidate's similarity is reduced by
  //   tempo_weight * ((start + length - target_end) / L)^2,
  // where target_end advances by target_length per patch: the warp is pulled toward a
  // constant rate of target_length / L source frames per output frame (L times the style's
  // cadence over the source's), and since the pull is on the accumulated position the
  // 2-frame steps average out to that rate rather than rounding to the nearest step.
  double target_length = 0;
  double tempo_weight = 0;
};

// Candidate lengths for patch length L: L + k * step for every integer k with
// |k * step| <= range * L (range 0 gives the rigid {L}).
std::vector<int> CandidateLengths(int patch_frames, double range, int step);

// What the converter (stream_stylizer.h, which Stylize runs over a whole clip) searches with:
// the candidate lengths for patch length L, CandidateLengths with a step of
// `stretch_step_seconds` (in frames, at least 1) when elastic, else the rigid {L};
std::vector<int> ConverterLengths(int patch_frames, bool elastic, double stretch_range, double stretch_step_seconds,
                                  double frame_rate);
// the tempo prior's target (ElasticSearch::target_length): L times the style's cadence over
// the source's, within `lengths`; 0 (no prior) when either cadence is 0;
double TempoTargetLength(int patch_frames, const std::vector<int>& lengths, double style_cadence, double source_cadence);
// and the weight of the main patch at output offset `offset` (0..L-1) against the seam patch
// over its nearer border: each is trusted most at its own centre, so 1 at the patch's centre,
// falling linearly to 0 at its borders.
double SeamWeight(int offset, int patch_frames);

struct PatchChoice {
  int source_start = 0;   // first source frame of the window
  int source_length = 0;  // frames it spans (one of the candidate lengths)
  int bank_patch = 0;     // index into StyleBank::patch_start
  float similarity = 0;   // cosine similarity of the chosen pair
};

class SourceBankProducts;  // elastic_patch_matcher.cc

// The search over one whitened source that stays as it is (a whole clip's, whitened once):
// its products with the bank are computed once, in row blocks as the choices reach them,
// and shared by every patch and seam choice. `whitened` and `bank` must outlive it.
// ChooseElasticPatch and MatchWindows below are one choice on a PatchSearch of their own.
class PatchSearch {
 public:
  PatchSearch(const RowMatrixXf& whitened, const StyleBank& bank);
  ~PatchSearch();
  PatchChoice Choose(int start, const ElasticSearch& search, double target_end);
  std::vector<PatchChoice> MatchWindows(const std::vector<double>& frames);

 private:
  const RowMatrixXf& whitened_;
  const StyleBank& bank_;
  std::unique_ptr<SourceBankProducts> products_;
};

// One greedy step: the best candidate length and bank patch for a patch whose window starts
// at row `start` of `whitened`, all candidates against the whole bank. The
// tempo prior's drift is measured against `target_end` (rows; used when search.target_length
// > 0).
PatchChoice ChooseElasticPatch(const RowMatrixXf& whitened, int start, const StyleBank& bank,
                               const ElasticSearch& search, double target_end);

// The most similar bank patch for each window of L rows of `whitened` sampled at `frames`
// (L fractional rows per window).
std::vector<PatchChoice> MatchWindows(const RowMatrixXf& whitened, const std::vector<double>& frames,
                                      const StyleBank& bank);

// The whitened source sampled (linear interpolation, clamped to its last frame) at the given
// fractional source frames.
RowMatrixXf SampleRows(const RowMatrixXf& sequence, const double* source_frames, int count);

}  // namespace motionstyle
