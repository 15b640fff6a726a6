// The edge between a user's rig and the model's skeleton: one way in, one way out.
//
// Every program that hands a clip to the model (the CLI, the server, the client's streams
// through the server, the benchmarks) brings it onto the model's skeleton with ToModelRig and takes the result back with
// FromModelRig, so there is one place where rigs, units and up axes are dealt with. A clip
// already on the model's skeleton (same joint names and parents, centimetres, +Y up) passes through untouched,
// so the bundled rig's results are exactly those of the model alone.
#pragma once

#include <vector>

#include "absl/status/statusor.h"
#include "motionstyle/model.h"
#include "motionstyle/retarget.h"
#include "motionstyle/rig.h"

namespace motionstyle {

// How clips of one user rig are brought onto the model and back.
struct RigBinding {
  bool retargeted = false;   // false: the rig is the model's own skeleton, cm, +Y up
  // The model's own skeleton in other units or another up axis (a bundled clip exported in
  // metres, Z up): only converted (InCommonFrame and back), exactly. Implies retargeted.
  bool units_only = false;
  RigPose user, model;       // set when retargeted
  double user_floor = 0;     // the user's floor height (FloorHeight), in the common frame
  double model_floor = 0;    // where user_floor goes on the model (0; the feet then stand on no
                             // floor of the model's: FromModelRig follows the input's instead)
};

// The humanoid roles of the model's own skeleton (+Y up, centimetres). FAILED_PRECONDITION
// when it has none.
absl::StatusOr<Rig> ModelRig(const Model& model);

// The model's own rig: the bundled naming convention on its skeleton, +Y up, centimetres,
// with the layout's reference (mean training) pose as its reference pose.
absl::StatusOr<RigPose> ModelRigPose(const Model& model);

// The binding of `clip`'s rig: found with FindRig(clip, options), its floor from `clip`'s
// frames. A clip with the model's joint names and parents is not retargeted: passed through
// in centimetres +Y up (as detected or given), converted otherwise (units_only). Errors are
// FindRig's (not a humanoid, naming the missing roles; a bad option).
absl::StatusOr<RigBinding> BindRig(const Model& model, const Clip& clip, const RigOptions& options = {});

// `clip` on the model's skeleton, frame for frame at its own frame rate (the model's codec
// resamples). A clip of a rig that is not `binding`'s gives garbage: bind each rig once.
Clip ToModelRig(const RigBinding& binding, const Clip& clip);

// `clip` made canonical for the model in one step: bound (BindRig), on the model's skeleton
// (ToModelRig) and at the model's frame rate. What a registered style is stored and
// identified as (StyleIdOf); errors are BindRig's.
absl::StatusOr<Clip> CanonicalClip(const Model& model, const Clip& clip, const RigOptions& options = {});

// Where FromModelRig keeps a result's feet against its input's floor, carried from call to
// call by a stream (its messages): running averages of the lowest foot's height (the common
// frame, the rig's units), the input's and the result's.
struct FloorFollow {
  long frames = 0;  // result frames so far
  double input = 0, output = 0;
};

// A result on the model's skeleton back on the user's rig: the same hierarchy and offsets as
// `user_source` (the clip the binding was made from, or one on the same rig), mapped joints
// from `on_model`, every other joint `user_source`'s own rotation at the source time each
// output frame shows (`source_time`, seconds; empty: frame for frame), so fingers and helper
// bones move in step with the warped timing. At `on_model`'s frame rate.
//
// Through another rig the result stands on the input's floor: the model's legs mapped onto
// the user's stand higher or lower than the input's own (a walk through the CMU rig 3 cm
// lower), so each frame's pelvis is raised by the input's lowest foot less the result's,
// each a running average with a time constant of a second (read every 4th frame; the
// input's at the source time the frame shows), from the first frame's heights on. Only
// heights move: every joint's horizontal path is Retarget's. A slope in the input's floor
// is followed within about a second. `floor` carries the averages on from a previous call
// (a stream's messages); null: this clip alone.
Clip FromModelRig(const RigBinding& binding, const Clip& on_model, const Clip& user_source,
                  const std::vector<double>& source_time, FloorFollow* floor = nullptr);

// `clip` (of `from`'s rig) on `to`'s rig through the model's skeleton: ToModelRig, then
// Retarget onto `to`'s (what `motionstyle retarget --to-rig` writes), frame for frame. It
// stands on `to`'s floor as the input stands on its own: its lowest foot over the clip
// (FloorHeight) is moved onto to.user_floor, by one height for every frame, since the legs
// mapped twice through skeletons of other proportions left it up to 14 cm above it or 3 cm
// under (bench/RESULTS.md, "Rig to rig"). Every joint's horizontal path is Retarget's. Onto
// the model's own rig (`to` not retargeted): ToModelRig's result.
Clip RigToRig(const RigBinding& from, const RigBinding& to, const Clip& clip);

}  // namespace motionstyle
