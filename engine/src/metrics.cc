#include "motionstyle/metrics.h"

#include <algorithm>

namespace motionstyle {

double MeanJointPositionError(const FeatureLayout& layout, const Clip& a, const Clip& b) {
  const std::vector<Vec3> pa = WorldPositions(a), pb = WorldPositions(b);
  const int frames = std::min(a.num_frames, b.num_frames);
  const int joints = a.num_joints();
  double sum = 0;
  long count = 0;
  for (int f = 0; f < frames; ++f) {
    for (int j : layout.rotating_joints) {
      sum += (pa[static_cast<std::size_t>(f) * joints + j] - pb[static_cast<std::size_t>(f) * joints + j]).norm();
      ++count;
    }
  }
  return count == 0 ? 0 : sum / count;
}

}  // namespace motionstyle
