#include "motionstyle/model_rig.h"

#include <algorithm>
#include <cmath>

#include "motionstyle/feature_layout.h"

namespace motionstyle {

absl::StatusOr<Rig> ModelRig(const Model& model) {
  RigOptions options;
  options.up = "y";
  options.units = "cm";
  auto rig = FindRig(RestClip(model.layout.skeleton, 1, model.layout.frame_rate), options);
  if (!rig.ok()) return absl::FailedPreconditionError("the model's own skeleton has no humanoid rig: " + std::string(rig.status().message()));
  return rig;
}

absl::StatusOr<RigPose> ModelRigPose(const Model& model) {
  const FeatureLayout& layout = model.layout;
  auto rig = ModelRig(model);
  if (!rig.ok()) return rig.status();
  std::vector<Quat> local(layout.skeleton.num_joints(), Quat::Identity());
  for (std::size_t i = 0; i < layout.rotating_joints.size(); ++i) local[layout.rotating_joints[i]] = layout.reference[i];
  return MakeRigPose(layout.skeleton, *rig, std::move(local));
}

absl::StatusOr<RigBinding> BindRig(const Model& model, const Clip& clip, const RigOptions& options) {
  RigBinding binding;
  const bool models_skeleton = DescribeSkeletonMismatch(model.layout, clip.skeleton).empty() && options.map.empty();
  auto rig = FindRig(clip, options);
  if (models_skeleton && (!rig.ok() || (rig->cm_per_unit == 1 && rig->up_axis == Vec3::UnitY()))) return binding;
  if (!rig.ok()) return rig.status();
  auto model_pose = ModelRigPose(model);
  if (!model_pose.ok()) return model_pose.status();
  binding.retargeted = true;
  binding.units_only = models_skeleton;
  binding.model = *std::move(model_pose);
  binding.user = MakeRigPose(clip, *rig);
  binding.user_floor = FloorHeight(clip, binding.user);
  return binding;
}

Clip ToModelRig(const RigBinding& binding, const Clip& clip) {
  if (!binding.retargeted) return clip;
  if (binding.units_only) return InCommonFrame(clip, binding.user.rig);
  return Retarget(clip, binding.user, binding.user_floor, binding.model, binding.model_floor);
}

absl::StatusOr<Clip> CanonicalClip(const Model& model, const Clip& clip, const RigOptions& options) {
  auto binding = BindRig(model, clip, options);
  if (!binding.ok()) return binding.status();
  Clip canonical = ToModelRig(*binding, clip);
  const double rate = model.layout.frame_rate;
  if (!SameFrameRate(canonical.frame_rate, rate)) canonical = Resample(canonical, rate);
  return canonical;
}

namespace {

constexpr double kFloorFollowSeconds = 1.0;
constexpr int kFloorEvery = 4;  // result frames per reading of the feet (they cost 2 % of a stylisation each frame)

// Raises a frame of a clip on `pose`'s rig by a height of the common frame: its pelvis,
// whose translation Retarget writes in the file's frame.
class Lift {
 public:
  explicit Lift(const RigPose& pose)
      : up_(pose.to_common.conjugate() * Vec3::UnitY()), pelvis_(pose.rig.joint(Role::kPelvis)) {}
  void Raise(double height, int frame, Clip* clip) const { clip->translation(frame, pelvis_) += height * up_; }

 private:
  Vec3 up_;
  int pelvis_;
};

// FromModelRig's floor: raises each frame by the input's running lowest foot less the
// result's, both read before.
void FollowInputFloor(const RigBinding& binding, const Clip& user_source, const std::vector<double>& source_time,
                      FloorFollow* follow, Clip* out) {
  if (out->num_frames == 0 || user_source.num_frames == 0) return;
  FootHeights heights(binding.user);
  const double a = 1 - std::exp(-kFloorEvery / (kFloorFollowSeconds * out->frame_rate));
  const Lift lift(binding.user);
  for (int f = 0; f < out->num_frames; ++f) {
    if (follow->frames % kFloorEvery == 0) {
      const double t = source_time.empty() ? f : source_time[f] * user_source.frame_rate;
      const int i = static_cast<int>(std::clamp(std::lround(t), 0L, static_cast<long>(user_source.num_frames - 1)));
      const double input = heights.Lowest(user_source, i), output = heights.Lowest(*out, f);
      const double b = follow->frames == 0 ? 1 : a;
      follow->input += b * (input - follow->input);
      follow->output += b * (output - follow->output);
    }
    ++follow->frames;
    lift.Raise(follow->input - follow->output, f, out);
  }
}

}  // namespace

Clip FromModelRig(const RigBinding& binding, const Clip& on_model, const Clip& user_source,
                  const std::vector<double>& source_time, FloorFollow* floor) {
  if (!binding.retargeted) return on_model;
  if (binding.units_only) return FromCommonFrame(on_model, binding.user.rig);
  Clip out = Retarget(on_model, binding.model, binding.model_floor, binding.user, binding.user_floor,
                      {&user_source, source_time});
  FloorFollow alone;
  FollowInputFloor(binding, user_source, source_time, floor ? floor : &alone, &out);
  return out;
}

Clip RigToRig(const RigBinding& from, const RigBinding& to, const Clip& clip) {
  const Clip on_model = ToModelRig(from, clip);
  if (!to.retargeted) return on_model;
  Clip out = Retarget(on_model, to.model, to.model_floor, to.user, to.user_floor);
  if (out.num_frames == 0) return out;
  const double height = to.user_floor - FloorHeight(out, to.user);
  const Lift lift(to.user);
  for (int f = 0; f < out.num_frames; ++f) lift.Raise(height, f, &out);
  return out;
}

}  // namespace motionstyle
