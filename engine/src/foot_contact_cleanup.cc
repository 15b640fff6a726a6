#include "motionstyle/foot_contact_cleanup.h"

#include <algorithm>
#include <cmath>

#include "motionstyle/gait.h"

namespace motionstyle {
namespace {

struct Leg {
  int hip = -1, knee = -1, ankle = -1, contact = -1;
  // The knee's flexion axis in its parent's (the thigh's) frame, which is also its own:
  // the axis of the training data's mean knee rotation (FeatureLayout::reference). Zero when
  // the layout gives none (identity references): the knee then bends in the leg's plane.
  Vec3 hinge = Vec3::Zero();
};

// Below this mean bend the reference rotation's axis says nothing about the knee's hinge.
constexpr double kMinHingeDegrees = 5;

// Hip, knee and ankle on the way from the trajectory joint down to `contact`: the first three
// joints below the trajectory joint (the contact may be the ankle itself or below it).
Leg FindLeg(const FeatureLayout& layout, int contact) {
  std::vector<int> chain;
  for (int j = contact; j >= 0 && j != layout.trajectory_joint; j = layout.skeleton.parents[j]) chain.push_back(j);
  Leg leg;
  if (chain.size() < 3 || contact < 0) return leg;
  std::reverse(chain.begin(), chain.end());
  leg = {chain[0], chain[1], chain[2], contact};
  const auto& rotating = layout.rotating_joints;
  const auto it = std::find(rotating.begin(), rotating.end(), leg.knee);
  if (it != rotating.end() && static_cast<std::size_t>(it - rotating.begin()) < layout.reference.size()) {
    const Eigen::AngleAxisd mean(layout.reference[it - rotating.begin()]);
    if (std::abs(mean.angle()) > kMinHingeDegrees * M_PI / 180) leg.hinge = mean.axis().normalized();
  }
  return leg;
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

// The same with the knee a hinge: the knee turns about its own flexion axis by the angle that
// gives the hip-ankle distance (closed form, the smallest turn), then the hip takes the rest,
// swinging the leg the least that points it at `target`. The knee's off-axis rotation stays
// what it was, as in real motion (every knee of the bundled data bends about one axis).
void SolveHinge(const Leg& leg, const Vec3& target, const std::vector<Quat>& world_rotation,
                const std::vector<Vec3>& world_position, Quat* hip_local, Quat* knee_local) {
  const Vec3 a = world_position[leg.hip], b = world_position[leg.knee], c = world_position[leg.ankle];
  const double lab = (b - a).norm(), lcb = (c - b).norm();
  if (lab < 1e-9 || lcb < 1e-9) return;
  const double lat = std::clamp((target - a).norm(), 1e-6, (lab + lcb) * 0.9999);
  const Quat& hip_world = world_rotation[leg.hip];
  const Vec3 n = (hip_world * leg.hinge).normalized();  // the knee's axis in the world
  // c(t) = b + R(n, t) (c - b); |c(t) - a|^2 = lat^2 is K + A cos t + B sin t = C.
  const Vec3 u = c - b, u_axis = u.dot(n) * n, u_perp = u - u_axis, thigh = b - a;
  const double K = thigh.dot(u_axis), A = thigh.dot(u_perp), B = thigh.dot(n.cross(u_perp));
  const double C = 0.5 * (lat * lat - lab * lab - lcb * lcb), R = std::hypot(A, B);
  double turn = 0;
  if (R > 1e-9) {
    const double phi = std::atan2(B, A), d = SafeAcos((C - K) / R);
    const auto wrapped = [](double t) { return std::remainder(t, 2 * M_PI); };
    const double t1 = wrapped(phi + d), t2 = wrapped(phi - d);
    turn = std::abs(t1) <= std::abs(t2) ? t1 : t2;
  }
  const Quat knee_turn(Eigen::AngleAxisd(turn, leg.hinge));
  *knee_local = (knee_turn * *knee_local).normalized();
  const Vec3 c_new = b + Quat(Eigen::AngleAxisd(turn, n)) * u;
  if ((c_new - a).norm() < 1e-9 || (target - a).norm() < 1e-9) return;
  const Quat swing = Quat::FromTwoVectors(c_new - a, target - a);
  *hip_local = (*hip_local * (hip_world.conjugate() * swing * hip_world)).normalized();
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
      if (leg.hinge.squaredNorm() > 0)
        SolveHinge(leg, world_position[leg.ankle] + d, world_rotation, world_position, &out.rotation(f, leg.hip),
                   &out.rotation(f, leg.knee));
      else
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
