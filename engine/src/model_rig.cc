#include "motionstyle/model_rig.h"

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

Clip FromModelRig(const RigBinding& binding, const Clip& on_model, const Clip& user_source,
                  const std::vector<double>& source_time) {
  if (!binding.retargeted) return on_model;
  if (binding.units_only) return FromCommonFrame(on_model, binding.user.rig);
  return Retarget(on_model, binding.model, binding.model_floor, binding.user, binding.user_floor,
                  {&user_source, source_time});
}

}  // namespace motionstyle
