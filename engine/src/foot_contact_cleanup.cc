#include "motionstyle/foot_contact_cleanup.h"

#include <algorithm>
#include <cmath>

#include "motionstyle/gait.h"

namespace motionstyle {
namespace {

struct Leg {
  int hip = -1, knee = -1, ankle = -1, contact = -1;
};

// Hip, knee and ankle on the way from the trajectory joint down to `contact`: the first three
// joints below the trajectory joint (the contact may be the ankle itself or below it).
Leg FindLeg(const FeatureLayout& layout, int contact) {
  std::vector<int> chain;
  for (int j = contact; j >= 0 && j != layout.trajectory_joint; j = layout.skeleton.parents[j]) chain.push_back(j);
  Leg leg;
  if (chain.size() < 3 || contact < 0) return leg;
  std::reverse(chain.begin(), chain.end());
  return {chain[0], chain[1], chain[2], contact};
}

double SafeAcos(double x) { return std::acos(std::clamp(x, -1.0, 1.0)); }

// Rotates hip and knee (local rotations of one frame) so the ankle moves to `target`, as in
// the two-joint IK of Holden's game-animation notes: first the knee opens or closes to give the
// hip-ankle distance, then the hip swings the chain onto the target's direction.
// The knee bends in the plane of the hip-ankle line and the character's `forward`
// direction, not the plane through the current knee: on a nearly straight leg that plane
// follows rounding noise and the knee would flip behind the leg from frame to frame.
void SolveTwoBone(const Leg& leg, const Vec3& target, const Vec3& forward, const std::vector<Quat>& world_rotation,
                  const std::vector<Vec3>& world_position, Quat* hip_local, Quat* knee_local) {
  const Vec3 a = world_position[leg.hip], b = world_position[leg.knee], c = world_position[leg.ankle];
  const double lab = (b - a).norm(), lcb = (b - c).norm();
  if (lab < 1e-9 || lcb < 1e-9) return;
  const double lat = std::clamp((target - a).norm(), 1e-6, (lab + lcb) * 0.9999);
  const Vec3 ac = (c - a).normalized(), ab = (b - a).normalized(), ba = -ab, bc = (c - b).normalized();
  const Vec3 at = (target - a).normalized();
  const double ac_ab_0 = SafeAcos(ac.dot(ab)), ba_bc_0 = SafeAcos(ba.dot(bc)), ac_at_0 = SafeAcos(ac.dot(at));
  const double ac_ab_1 = SafeAcos((lcb * lcb - lab * lab - lat * lat) / (-2 * lab * lat));
  const double ba_bc_1 = SafeAcos((lat * lat - lab * lab - lcb * lcb) / (-2 * lab * lcb));
  Vec3 axis0 = ac.cross(forward);
  if (axis0.norm() < 1e-9) return;  // the leg points along `forward`: no knee plane to use
  axis0.normalize();
  Vec3 axis1 = ac.cross(at);
  const bool swing = axis1.norm() > 1e-9;
  if (swing) axis1.normalize();
  const Quat a_inv = world_rotation[leg.hip].conjugate(), b_inv = world_rotation[leg.knee].conjugate();
  const Quat r0 = QuatFromAxisAngle(a_inv * axis0, ac_ab_1 - ac_ab_0);
  const Quat r1 = QuatFromAxisAngle(b_inv * axis0, ba_bc_1 - ba_bc_0);
  const Quat r2 = swing ? QuatFromAxisAngle(a_inv * axis1, ac_at_0) : Quat::Identity();
  *hip_local = (*hip_local * (r0 * r2)).normalized();
  *knee_local = (*knee_local * r1).normalized();
}

}  // namespace

Clip CleanUpFootContacts(const FeatureLayout& layout, const Clip& clip, const FootCleanupOptions& options,
                         const std::vector<double>& weight) {
  const FootJoints feet = FindFeet(layout);
  if (!feet.ok() || clip.num_frames == 0) return clip;
  const Leg legs[2] = {FindLeg(layout, feet.left), FindLeg(layout, feet.right)};
  const std::vector<bool> contact = FootContacts(layout, clip, options.contact_threshold);
  const std::vector<Vec3> world = WorldPositions(clip);
  const int joints = clip.num_joints(), frames = clip.num_frames;
  auto position = [&](int f, int j) { return world[static_cast<std::size_t>(f) * joints + j]; };

  // Per frame and side: the horizontal correction the foot should get, and its weight.
  // Inside a contact the pull is `strength`; it fades in over the `ramp_frames` before the
  // contact and out over those after, so the leg eases onto and off its anchor.
  std::vector<Vec3> shift(2 * static_cast<std::size_t>(frames), Vec3::Zero());
  std::vector<double> shift_weight(2 * static_cast<std::size_t>(frames), 0.0);
  for (int side = 0; side < 2; ++side) {
    if (legs[side].hip < 0) continue;
    for (int f = 0; f < frames;) {
      if (!contact[2 * static_cast<std::size_t>(f) + side]) { ++f; continue; }
      int end = f;
      while (end < frames && contact[2 * static_cast<std::size_t>(end) + side]) ++end;
      if (end - f >= options.min_contact_frames) {
        const Vec3 anchor = position((f + end) / 2, legs[side].contact);
        const int first = std::max(0, f - options.ramp_frames), last = std::min(frames, end + options.ramp_frames);
        for (int g = first; g < last; ++g) {
          const int outside = g < f ? f - g : g >= end ? g - end + 1 : 0;
          double w = options.strength * (1.0 - outside / (options.ramp_frames + 1.0));
          if (!weight.empty()) w *= weight[g];
          const std::size_t k = 2 * static_cast<std::size_t>(g) + side;
          if (w <= shift_weight[k]) continue;  // a neighbouring contact pulls harder here
          Vec3 d = anchor - position(g, legs[side].contact);
          d.y() = 0;
          // Capped rather than cut off, so the pull stays continuous as the distance grows.
          if (d.norm() > options.max_correction) d *= options.max_correction / d.norm();
          shift[k] = w * d;
          shift_weight[k] = w;
        }
      }
      f = end;
    }
  }

  Clip out = clip;
  std::vector<Quat> world_rotation(joints);
  std::vector<Vec3> world_position(joints);
  for (int f = 0; f < frames; ++f) {
    for (int side = 0; side < 2; ++side) {
      const Vec3& d = shift[2 * static_cast<std::size_t>(f) + side];
      const Leg& leg = legs[side];
      if (d.squaredNorm() < 1e-12) continue;
      ForwardKinematics(out.skeleton, &out.rotation(f, 0), &out.translation(f, 0), world_rotation.data(),
                        world_position.data());
      const Quat ankle_world = world_rotation[leg.ankle];
      const double heading = HeadingOf(layout, world_rotation[layout.trajectory_joint]);
      const Vec3 forward(std::sin(heading), 0, std::cos(heading));
      SolveTwoBone(leg, world_position[leg.ankle] + d, forward, world_rotation, world_position,
                   &out.rotation(f, leg.hip), &out.rotation(f, leg.knee));
      // Keep the ankle's world orientation, so the foot below it moves rigidly with the ankle.
      ForwardKinematics(out.skeleton, &out.rotation(f, 0), &out.translation(f, 0), world_rotation.data(),
                        world_position.data());
      out.rotation(f, leg.ankle) = (world_rotation[leg.knee].conjugate() * ankle_world).normalized();
    }
  }
  return out;
}

}  // namespace motionstyle
