// Motion the project makes itself: a small humanoid walking with a chosen cadence, speed and
// turn, for tests and benchmarks that must run without the real motion capture.
#pragma once

#include "motionstyle/clip.h"

namespace motionstyle {

// 15 joints, Y up, facing +Z, left on +X: Hips (the root), Spine, Chest, Neck, Head, and
// Shoulder/Elbow/Hand, UpperLeg/LowerLeg/Foot with _L and _R suffixes. Lengths in cm.
Skeleton SyntheticSkeleton();

struct SyntheticWalk {
  int frames = 300;
  double frame_rate = 30;
  double cadence = 1.8;      // steps per second (two steps per gait cycle)
  double speed = 110;        // cm/s along the heading
  double turn_rate = 0;      // radians per second (positive turns left)
  double arm_swing = 0.5;    // radians
  double phase = 0;          // radians, start of the gait cycle
};

// A walk on SyntheticSkeleton(): legs and arms swing in counter-phase, the pelvis bobs
// twice per cycle and the root travels along its heading.
Clip MakeSyntheticWalk(const SyntheticWalk& walk);

}  // namespace motionstyle
