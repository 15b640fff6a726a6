// A style clip prepared for the converter: what every stylisation against it needs, computed
// once (the server caches these). Built from the clip and its mirror image, encoded with one
// model; only valid with that model.
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "motionstyle/arm_reach.h"
#include "motionstyle/autoencoder.h"
#include "motionstyle/clip.h"
#include "motionstyle/latent_statistics.h"
#include "motionstyle/model.h"
#include "motionstyle/tensor_file.h"

namespace motionstyle {

namespace row_product {
class PreparedWeights;
}

// Patch length the method uses: 16 frames at 30 frames/s, scaled with the frame rate.
int DefaultPatchFrames(double frame_rate);

// Shortest patch the converter accepts: half the encoder's kernel, rounded up. A shorter
// patch would be swapped on the strength of frames it does not replace.
int MinimumPatchFrames(const Model& model);

struct StyleBank {
  std::string model_id;        // Model::id of the model that encoded it
  int patch_frames = 0;        // L
  double frame_rate = 30;      // the model's
  int clip_frames = 0;         // frames of the style clip (the mirror has as many)
  // Steps per second of the style clip (gait.h), 0 when it has no clear gait. The elastic
  // search pulls the source's timing toward it.
  double cadence = 0;
  LatentStatistics statistics;  // of the clip and its mirror together
  // Of the clip alone: what the offline converter whitens this clip with as a *source*, so a
  // stream whose source was registered beforehand whitens exactly as offline.
  LatentStatistics clip_statistics;
  // Whitened latents, frames x latent: the clip's frames, then the mirror's.
  RowMatrixXf whitened;
  // Root height per frame of `whitened` (the converter takes the output's height from the
  // style frames it used).
  std::vector<float> height;
  // Horizontal root speed per frame of `whitened` (length units per frame): the style's own
  // speed over ground, for RootMode::kStyleStride.
  std::vector<float> speed;
  // How much each frame of `whitened` stands (gait.h StandingOfLead: 1 where the feet do not
  // step). The standing term keeps a standing source's legs only where the style frames used
  // step; a style clip that stands holds its legs in the style itself. Empty in banks saved
  // before it existed: read as stepping.
  std::vector<float> standing;
  // Per frame of `whitened`: where the hands are (arm_reach.h), for the converter's gesture
  // term. Empty in banks saved before it existed (version 1 files without the tensor): the
  // converter then keeps no gestures against this style.
  ArmReachRows arm_reach;
  // The style's mean posture: the mean pose row (exp-maps from the layout's reference, not
  // normalised) of the clip and its mirror. Less the model's mean posture it is the posture
  // the style holds beyond an average walk's, which the converter's standing term gives a
  // standing source. Empty in banks saved before it existed: the term then keeps the
  // source's own legs against this style.
  Eigen::RowVectorXf mean_pose;
  // The patches: every window of L frames (stride 1) that lies inside the clip or inside the
  // mirror, by the row of `whitened` where it begins, and the Euclidean length of its
  // L x latent values (for cosine similarity). Derived from `whitened`; not serialised.
  std::vector<int> patch_start;
  std::vector<float> patch_norm;
  // `whitened` transposed and laid out once for the search's products with a source's rows
  // (row_product.h: no repacking of the bank per search, which a stream's many small
  // searches paid). Derived with the patches and shared by copies; not serialised. Null in
  // a bank put together by hand: the search then lays it out itself.
  std::shared_ptr<const row_product::PreparedWeights> search_weights;

  int num_patches() const { return static_cast<int>(patch_start.size()); }
  // Whether search_weights is there and of `whitened`'s shape (transposed): false for a bank
  // put together by hand, or whose latents were replaced by others of another length.
  bool has_search_weights() const;
  // Bytes held in memory (what a cache budget counts), search_weights included; of those,
  // search_weights' alone (0 without).
  std::size_t MemoryBytes() const;
  std::size_t SearchWeightsBytes() const;
};

// The bank of `style` (any frame rate: resampled to the model's; it must have the model's
// skeleton, and the error names the joints that differ). `patch_frames` 0 means the default.
// INVALID_ARGUMENT when the patch is shorter than MinimumPatchFrames or the clip (at the
// model's rate) is shorter than one patch.
absl::StatusOr<StyleBank> BuildStyleBank(const Model& model, const Clip& style, int patch_frames = 0);

// Whether `bank` has every table BuildStyleBank gives on `model` today: the hands where the
// model has arms (arm_reach), the standing frames where it has mirrored feet (standing), the
// mean posture. False for a bank built by an earlier version, which a caller that still has
// the clip builds again to give it the gesture and standing terms; true for a bank that
// lacks a table only because the model has nothing to fill it with.
bool StyleBankIsCurrent(const Model& model, const StyleBank& bank);

// The content address of a style clip: "sty_" + 16 lowercase hex digits, the FNV-1a 64-bit
// hash of the model id, the joint and frame counts and every frame's rotations (sign chosen
// with w >= 0) and translations quantised to 1e-6. `canonical` is CanonicalClip()'s
// (model_rig.h): on the model's skeleton at its frame rate, so the same motion from any rig
// or file rate gets one id.
std::string StyleIdOf(const std::string& model_id, const Clip& canonical);

// The same bank cut into patches of another length (the statistics and latents do not
// depend on it): a low-latency stream's shorter patches from a cached bank.
StyleBank WithPatchFrames(const StyleBank& bank, int patch_frames);

// The serialised form (statistics, whitened latents, heights, speeds, hands and the facts above) and back;
// patches are rebuilt on load. `source` names the file in errors.
TensorFile StyleBankToTensorFile(const StyleBank& bank);
absl::StatusOr<StyleBank> StyleBankFromTensorFile(const TensorFile& file, const std::string& source);
absl::Status SaveStyleBank(const StyleBank& bank, const std::string& path);
absl::StatusOr<StyleBank> LoadStyleBank(const std::string& path);

}  // namespace motionstyle
