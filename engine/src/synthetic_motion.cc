#include "motionstyle/synthetic_motion.h"

#include <cmath>

namespace motionstyle {

Skeleton SyntheticSkeleton() {
  Skeleton s;
  auto add = [&](const char* name, int parent, Vec3 offset, bool end = false) {
    s.names.push_back(name);
    s.parents.push_back(parent);
    s.offsets.push_back(offset);
    s.has_end_site.push_back(end);
    s.end_sites.push_back(end ? Vec3(0, 5, 0) : Vec3::Zero());
    return static_cast<int>(s.names.size()) - 1;
  };
  const int hips = add("Hips", -1, Vec3(0, 95, 0));
  const int spine = add("Spine", hips, Vec3(0, 12, 0));
  const int chest = add("Chest", spine, Vec3(0, 15, 0));
  const int neck = add("Neck", chest, Vec3(0, 18, 0));
  add("Head", neck, Vec3(0, 8, 0), true);
  for (const double side : {1.0, -1.0}) {
    const bool left = side > 0;
    const int shoulder = add(left ? "Shoulder_L" : "Shoulder_R", chest, Vec3(side * 17, 14, 0));
    const int elbow = add(left ? "Elbow_L" : "Elbow_R", shoulder, Vec3(0, -28, 0));
    add(left ? "Hand_L" : "Hand_R", elbow, Vec3(0, -25, 0), true);
  }
  for (const double side : {1.0, -1.0}) {
    const bool left = side > 0;
    const int upper = add(left ? "UpperLeg_L" : "UpperLeg_R", hips, Vec3(side * 9, -5, 0));
    const int lower = add(left ? "LowerLeg_L" : "LowerLeg_R", upper, Vec3(0, -42, 0));
    add(left ? "Foot_L" : "Foot_R", lower, Vec3(0, -42, 0), true);
  }
  return s;
}

Clip MakeSyntheticWalk(const SyntheticWalk& walk) {
  const Skeleton skeleton = SyntheticSkeleton();
  Clip clip = RestClip(skeleton, walk.frames, walk.frame_rate);
  const Vec3 x = Vec3::UnitX(), y = Vec3::UnitY();
  Vec3 position(0, 0, 0);
  double heading = 0;
  for (int f = 0; f < walk.frames; ++f) {
    const double t = f / walk.frame_rate;
    const double phase = walk.phase + M_PI * walk.cadence * t;  // one gait cycle = two steps
    const double swing = std::sin(phase);
    clip.rotation(f, 0) = QuatFromAxisAngle(y, heading) * QuatFromAxisAngle(x, 0.05 * std::sin(2 * phase));
    clip.translation(f, 0) = position + Vec3(0, 95 + 2.5 * std::cos(2 * phase), 0);
    clip.rotation(f, skeleton.Find("Spine")) = QuatFromAxisAngle(y, -0.15 * swing);
    for (const double side : {1.0, -1.0}) {
      const bool left = side > 0;
      const double leg = side * 0.45 * swing;  // thigh pitch, opposite legs in counter-phase
      const double knee = 0.6 * std::max(0.0, -side * std::cos(phase));
      clip.rotation(f, skeleton.Find(left ? "UpperLeg_L" : "UpperLeg_R")) = QuatFromAxisAngle(x, -leg);
      clip.rotation(f, skeleton.Find(left ? "LowerLeg_L" : "LowerLeg_R")) = QuatFromAxisAngle(x, knee);
      clip.rotation(f, skeleton.Find(left ? "Shoulder_L" : "Shoulder_R")) =
          QuatFromAxisAngle(x, leg * walk.arm_swing / 0.45) * QuatFromAxisAngle(Vec3::UnitZ(), side * 0.1);
      clip.rotation(f, skeleton.Find(left ? "Elbow_L" : "Elbow_R")) = QuatFromAxisAngle(x, -0.3 - 0.1 * side * swing);
    }
    const Vec3 forward(std::sin(heading), 0, std::cos(heading));
    position += forward * (walk.speed / walk.frame_rate);
    heading += walk.turn_rate / walk.frame_rate;
  }
  return clip;
}

}  // namespace motionstyle
