// The model applied to clips: clip -> features -> latents and back, at the model's frame
// rate, whatever the clip's.
#pragma once

#include "absl/status/statusor.h"
#include "motionstyle/clip.h"
#include "motionstyle/features.h"
#include "motionstyle/model.h"

namespace motionstyle {

// Features of `clip` at the model's frame rate (resampled when the clip's differs). The
// error names the joints that differ from the model's skeleton.
absl::StatusOr<Features> ModelFeatures(const Model& model, const Clip& clip);

// Latents (frames x latent) of features, normalised with the model's statistics.
RowMatrixXf EncodeFeatures(const Model& model, const Features& features);

// Features decoded from latents, with the trajectory taken from `trajectory_from`
// (same number of frames).
Features DecodeFeatures(const Model& model, const RowMatrixXf& latent, const Features& trajectory_from);

// The clip rebuilt from features on `like`'s skeleton (its proportions) and frame rate.
Clip ClipLike(const Model& model, const Features& features, const Clip& like);
// The same for a clip on the model's skeleton at the model's frame rate.
Clip ClipLike(const Model& model, Clip clip, const Clip& like);

// Encode then decode `clip`: what the model keeps of it, root trajectory unchanged.
absl::StatusOr<Clip> ReconstructClip(const Model& model, const Clip& clip);

}  // namespace motionstyle
