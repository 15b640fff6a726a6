#include "motionstyle/metrics.h"

#include <algorithm>
#include <cmath>

#include "motionstyle/gait.h"

namespace motionstyle {
namespace {

// World position of `joint` at `frame` in a frame-major WorldPositions result.
const Vec3& At(const std::vector<Vec3>& world, int joints, int frame, int joint) {
  return world[static_cast<std::size_t>(frame) * joints + joint];
}

// Length of `v` on the ground plane (its component along kUp removed).
double HorizontalNorm(const Vec3& v) { return (v - v.dot(kUp) * kUp).norm(); }

}  // namespace

double MeanJointPositionError(const FeatureLayout& layout, const Clip& a, const Clip& b) {
  const std::vector<Vec3> pa = WorldPositions(a), pb = WorldPositions(b);
  const int frames = std::min(a.num_frames, b.num_frames);
  const int joints = a.num_joints();
  double sum = 0;
  long count = 0;
  for (int f = 0; f < frames; ++f) {
    for (int j : layout.rotating_joints) {
      sum += (At(pa, joints, f, j) - At(pb, joints, f, j)).norm();
      ++count;
    }
  }
  return count == 0 ? 0 : sum / count;
}

double FootSkating(const FeatureLayout& layout, const Clip& clip, double contact_threshold) {
  const FootJoints feet = FindFeet(layout);
  if (!feet.ok() || clip.num_frames < 2) return 0;
  const std::vector<bool> contacts = FootContacts(layout, clip, contact_threshold);
  const std::vector<Vec3> world = WorldPositions(clip);
  const int joints = clip.num_joints();
  const int foot[2] = {feet.left, feet.right};
  double sum = 0;
  long count = 0;
  for (int f = 0; f + 1 < clip.num_frames; ++f) {
    for (int side = 0; side < 2; ++side) {
      if (!contacts[2 * static_cast<std::size_t>(f) + side]) continue;
      sum += HorizontalNorm(At(world, joints, f + 1, foot[side]) - At(world, joints, f, foot[side]));
      ++count;
    }
  }
  return count == 0 ? 0 : sum / count * clip.frame_rate;
}

double MeanJointJerk(const FeatureLayout& layout, const Clip& clip) {
  if (clip.num_frames < 4 || layout.rotating_joints.empty()) return 0;
  const std::vector<Vec3> world = WorldPositions(clip);
  const int joints = clip.num_joints();
  double sum = 0;
  long count = 0;
  for (int f = 0; f + 3 < clip.num_frames; ++f) {
    for (int j : layout.rotating_joints) {
      // Third finite difference: p3 - 3 p2 + 3 p1 - p0.
      const Vec3 d3 = At(world, joints, f + 3, j) - 3 * At(world, joints, f + 2, j) +
                      3 * At(world, joints, f + 1, j) - At(world, joints, f, j);
      sum += d3.norm();
      ++count;
    }
  }
  return sum / count * std::pow(clip.frame_rate, 3);
}

double MaxBoneLengthError(const Clip& clip, const Clip& reference) {
  const std::vector<Vec3> world = WorldPositions(clip);
  const int joints = clip.num_joints();
  // Parents precede children, so the pelvis' descendants all come after it.
  const int pelvis = joints == 0 ? 0 : FindTrajectoryJoint(clip.skeleton);
  double worst = 0;
  for (int f = 0; f < clip.num_frames; ++f) {
    for (int j = pelvis + 1; j < joints; ++j) {
      const int parent = clip.skeleton.parents[j];
      const double length = (At(world, joints, f, j) - At(world, joints, f, parent)).norm();
      worst = std::max(worst, std::abs(length - reference.skeleton.offsets[j].norm()));
    }
  }
  return worst;
}

bool AllFinite(const Clip& clip) {
  const auto finite_rotation = [](const Quat& q) { return q.coeffs().allFinite(); };
  const auto finite_translation = [](const Vec3& t) { return t.allFinite(); };
  return std::all_of(clip.rotations.begin(), clip.rotations.end(), finite_rotation) &&
         std::all_of(clip.translations.begin(), clip.translations.end(), finite_translation);
}

QualityReport MeasureQuality(const FeatureLayout& layout, const Clip& clip, const Clip& bone_reference,
                             double contact_threshold) {
  QualityReport report;
  report.cadence = Cadence(layout, clip);
  report.skating = FootSkating(layout, clip, contact_threshold);
  report.jerk = MeanJointJerk(layout, clip);
  report.bone_length_error = MaxBoneLengthError(clip, bone_reference);
  report.finite = AllFinite(clip);
  return report;
}

}  // namespace motionstyle
