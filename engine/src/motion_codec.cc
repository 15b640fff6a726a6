#include "motionstyle/motion_codec.h"

#include <cmath>

namespace motionstyle {

absl::StatusOr<Features> ModelFeatures(const Model& model, const Clip& clip) {
  if (!SameFrameRate(clip.frame_rate, model.layout.frame_rate))
    return ToFeatures(model.layout, Resample(clip, model.layout.frame_rate));
  return ToFeatures(model.layout, clip);
}

RowMatrixXf EncodeFeatures(const Model& model, const Features& features) {
  return Encode(model.weights, model.normalisation.Apply(features.pose));
}

Features DecodeFeatures(const Model& model, const RowMatrixXf& latent, const Features& trajectory_from) {
  Features out = trajectory_from;
  out.pose = model.normalisation.Undo(Decode(model.weights, latent));
  return out;
}

Clip ClipLike(const Model& model, const Features& features, const Clip& like) {
  return ClipLike(model, ToClip(model.layout, features), like);
}

Clip ClipLike(const Model& model, Clip clip, const Clip& like) {
  if (!SameFrameRate(like.frame_rate, clip.frame_rate)) clip = Resample(clip, like.frame_rate);
  // Keep the user's proportions: rotations carry the motion, offsets stay theirs.
  const int t = model.layout.trajectory_joint;
  clip.skeleton = like.skeleton;
  for (int f = 0; f < clip.num_frames; ++f)
    for (int j = 0; j < clip.num_joints(); ++j)
      if (j != t) clip.translation(f, j) = like.skeleton.offsets[j];
  return clip;
}

absl::StatusOr<Clip> ReconstructClip(const Model& model, const Clip& clip) {
  auto features = ModelFeatures(model, clip);
  if (!features.ok()) return features.status();
  const Features decoded = DecodeFeatures(model, EncodeFeatures(model, *features), *features);
  return ClipLike(model, decoded, clip);
}

}  // namespace motionstyle
