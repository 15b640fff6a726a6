#include "motionstyle/rig_stream.h"

#include <algorithm>
#include <utility>

namespace motionstyle {

RigStream::RigStream(const Model& model, RigOptions options, int keep_frames)
    : model_(model), options_(std::move(options)), keep_frames_(std::max(keep_frames, 1)) {}

absl::Status RigStream::CheckRig(const Skeleton& skeleton, double frame_rate, const RigOptions& options) {
  return FindRig(RestClip(skeleton, 1, frame_rate), options).status();
}

absl::StatusOr<const Clip*> RigStream::In(const Clip& frames) {
  if (!binding_) {
    auto binding = BindRig(model_, frames, options_);
    if (!binding.ok()) return binding.status();
    binding_ = *std::move(binding);
    recent_ = RestClip(frames.skeleton, 0, frames.frame_rate);
  }
  if (!binding_->retargeted) return &frames;  // the model's own skeleton, cm, +Y up
  const std::size_t joints = static_cast<std::size_t>(recent_.num_joints());
  recent_.rotations.insert(recent_.rotations.end(), frames.rotations.begin(), frames.rotations.end());
  recent_.translations.insert(recent_.translations.end(), frames.translations.begin(), frames.translations.end());
  recent_.num_frames += frames.num_frames;
  if (recent_.num_frames > 2 * keep_frames_) {
    const int drop = recent_.num_frames - keep_frames_;
    recent_.rotations.erase(recent_.rotations.begin(), recent_.rotations.begin() + drop * joints);
    recent_.translations.erase(recent_.translations.begin(), recent_.translations.begin() + drop * joints);
    recent_.num_frames = keep_frames_;
    recent_first_ += drop;
  }
  on_model_ = ToModelRig(*binding_, frames);
  return &on_model_;
}

void RigStream::Out(std::vector<StreamFrame>* frames) {
  if (frames->empty() || !binding_ || !binding_->retargeted) return;
  const Skeleton& skeleton = model_.layout.skeleton;
  const double rate = model_.layout.frame_rate;
  const std::size_t joints = static_cast<std::size_t>(skeleton.num_joints());
  Clip on_model = RestClip(skeleton, static_cast<int>(frames->size()), rate);
  std::vector<double> times;  // seconds of recent_
  for (std::size_t f = 0; f < frames->size(); ++f) {
    const StreamFrame& frame = (*frames)[f];
    std::copy(frame.rotations.begin(), frame.rotations.end(), on_model.rotations.begin() + f * joints);
    std::copy(frame.translations.begin(), frame.translations.end(), on_model.translations.begin() + f * joints);
    times.push_back(frame.source_time - recent_first_ / rate);
  }
  const Clip out = FromModelRig(*binding_, on_model, recent_, times, &floor_);
  const std::size_t out_joints = static_cast<std::size_t>(out.num_joints());
  for (std::size_t f = 0; f < frames->size(); ++f) {
    StreamFrame& frame = (*frames)[f];
    frame.rotations.assign(out.rotations.begin() + f * out_joints, out.rotations.begin() + (f + 1) * out_joints);
    frame.translations.assign(out.translations.begin() + f * out_joints, out.translations.begin() + (f + 1) * out_joints);
  }
}

}  // namespace motionstyle
