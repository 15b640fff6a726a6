// A stream on a user's rig: its messages brought onto the model's skeleton, its stylised
// frames taken back, one message at a time (model_rig.h's edge for a StreamStylizer).
//
// The rig is bound (up axis, floor) on the first message's frames. The recent input is kept,
// bounded, so that each output frame's unmapped joints (fingers, helpers) take the input's
// own rotations at the source time it shows.
#pragma once

#include <optional>
#include <vector>

#include "absl/status/statusor.h"
#include "motionstyle/model_rig.h"
#include "motionstyle/stream_stylizer.h"

namespace motionstyle {

class RigStream {
 public:
  // `keep_frames`: how far behind the newest input frame an output frame may show (the
  // stream's lookahead plus its largest elastic drift); the input kept is at most twice that.
  RigStream(const Model& model, RigOptions options, int keep_frames);

  // INVALID_ARGUMENT when the skeleton is no humanoid or an option is bad (BindRig's
  // errors), checked on a rest pose: call before the first frames to refuse early.
  static absl::Status CheckRig(const Skeleton& skeleton, double frame_rate, const RigOptions& options);

  // The message's frames on the model's skeleton; binds on the first call (BindRig's errors).
  // Valid until the next call: `frames` itself when the rig passes through (the model's own
  // skeleton, cm, +Y up: nothing copied per message), else a clip this stream holds.
  absl::StatusOr<const Clip*> In(const Clip& frames);

  // Stylised frames (on the model's skeleton, as the StreamStylizer gives them) back on the
  // input's rig, in place, standing on the input's floor as the whole clip's would
  // (FromModelRig).
  void Out(std::vector<StreamFrame>* frames);

 private:
  const Model& model_;
  RigOptions options_;
  int keep_frames_;
  std::optional<RigBinding> binding_;
  Clip recent_;             // the input's last frames, on its rig
  long recent_first_ = 0;   // stream index of recent_'s first frame
  FloorFollow floor_;       // FromModelRig's floor, message to message
  Clip on_model_;           // In's result on a retargeted rig
};

}  // namespace motionstyle
