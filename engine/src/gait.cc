#include "motionstyle/gait.h"

#include <algorithm>
#include <cmath>

namespace motionstyle {
namespace {

// World positions of every joint in the layout's reference pose (its mean rotations). Not the
// zero-rotation pose: some exporters (bandai) rest their bones along X, lying down.
std::vector<Vec3> ReferencePositions(const FeatureLayout& layout) {
  const Skeleton& skeleton = layout.skeleton;
  const int n = skeleton.num_joints();
  std::vector<Quat> rotations(n, Quat::Identity()), world_rotations(n);
  for (std::size_t i = 0; i < layout.rotating_joints.size(); ++i) rotations[layout.rotating_joints[i]] = layout.reference[i];
  std::vector<Vec3> world(n);
  ForwardKinematics(skeleton, rotations.data(), skeleton.offsets.data(), world_rotations.data(), world.data());
  return world;
}

// Lag (in frames, fractional) of the highest autocorrelation peak of `x` between min_lag and
// max_lag, or 0 when no peak reaches `min_correlation`.
double AutocorrelationPeriod(const double* x, int n, int min_lag, int max_lag, double min_correlation) {
  max_lag = std::min(max_lag, n / 2);
  if (max_lag <= min_lag + 1) return 0;
  double mean = 0;
  for (int i = 0; i < n; ++i) mean += x[i];
  mean /= n;
  std::vector<double> centred(n);
  for (int i = 0; i < n; ++i) centred[i] = x[i] - mean;
  // Normalised per lag (a Pearson correlation of the overlapping parts), so the shorter
  // overlap of long lags is not penalised.
  auto correlation = [&](int lag) {
    double xy = 0, xx = 0, yy = 0;
    for (int i = 0; i + lag < n; ++i) {
      xy += centred[i] * centred[i + lag];
      xx += centred[i] * centred[i];
      yy += centred[i + lag] * centred[i + lag];
    }
    return xx > 0 && yy > 0 ? xy / std::sqrt(xx * yy) : 0.0;
  };
  // The first local maximum that clears the bar: later peaks are its multiples. Lags are
  // correlated as the scan reaches them (a stream asks at every decision; the peak comes
  // early), each one once.
  std::vector<double> r(max_lag + 2);
  r[min_lag - 1] = correlation(min_lag - 1);
  r[min_lag] = correlation(min_lag);
  for (int lag = min_lag; lag <= max_lag; ++lag) {
    r[lag + 1] = correlation(lag + 1);
    if (r[lag] < min_correlation || r[lag] < r[lag - 1] || r[lag] < r[lag + 1]) continue;
    const double a = r[lag - 1], b = r[lag], c = r[lag + 1];
    const double curvature = a - 2 * b + c;
    const double shift = curvature < 0 ? 0.5 * (a - c) / curvature : 0;
    return lag + std::clamp(shift, -0.5, 0.5);
  }
  return 0;
}

}  // namespace

FootJoints FindFeet(const FeatureLayout& layout) {
  const std::vector<Vec3> rest = ReferencePositions(layout);
  FootJoints feet;
  double lowest = INFINITY;
  for (int j = 0; j < layout.skeleton.num_joints(); ++j) {
    const int partner = layout.mirror_partner[j];
    if (partner == j) continue;
    const double height = std::max(rest[j].dot(kUp), rest[partner].dot(kUp));
    // Left is the side of the lateral axis (+X on a skeleton facing +Z).
    if (height < lowest - 1e-9 && rest[j].x() > rest[partner].x()) {
      lowest = height;
      feet = {j, partner};
    }
  }
  return feet;
}

std::vector<double> FootLead(const FeatureLayout& layout, const FootJoints& feet, const Clip& clip) {
  if (!feet.ok()) return {};
  const std::vector<int> chain = WithAncestors(clip.skeleton, {feet.left, feet.right, layout.trajectory_joint});
  const int joints = clip.num_joints();
  std::vector<Quat> world_rotations(joints);
  std::vector<Vec3> positions(joints);
  std::vector<double> lead(clip.num_frames);
  for (int f = 0; f < clip.num_frames; ++f) {
    ForwardKinematics(clip.skeleton, chain, &clip.rotation(f, 0), &clip.translation(f, 0), world_rotations.data(),
                      positions.data());
    const double heading = HeadingOf(layout, world_rotations[layout.trajectory_joint]);
    const Vec3 forward(std::sin(heading), 0, std::cos(heading));
    lead[f] = (positions[feet.left] - positions[feet.right]).dot(forward);
  }
  return lead;
}

double CadenceOfFootLead(const double* lead, int count, double frame_rate) {
  if (count < 8) return 0;
  const double period = AutocorrelationPeriod(lead, count, static_cast<int>(std::floor(0.4 * frame_rate)),
                                              static_cast<int>(std::ceil(3.0 * frame_rate)), 0.3);
  return period > 0 ? 2 * frame_rate / period : 0;
}

double Cadence(const FeatureLayout& layout, const Clip& clip) {
  const std::vector<double> lead = FootLead(layout, FindFeet(layout), clip);
  return CadenceOfFootLead(lead.data(), static_cast<int>(lead.size()), clip.frame_rate);
}

std::vector<bool> FootContacts(const FeatureLayout& layout, const Clip& clip, double threshold) {
  const FootJoints feet = FindFeet(layout);
  std::vector<bool> contacts(2 * static_cast<std::size_t>(clip.num_frames), false);
  if (!feet.ok() || clip.num_frames == 0) return contacts;
  const std::vector<Vec3> world = WorldPositions(clip);
  const int joints = clip.num_joints();
  const int foot[2] = {feet.left, feet.right};
  for (int side = 0; side < 2; ++side) {
    std::vector<double> height(clip.num_frames);
    for (int f = 0; f < clip.num_frames; ++f)
      height[f] = world[static_cast<std::size_t>(f) * joints + foot[side]].dot(kUp);
    std::vector<double> sorted = height;
    const auto nth = sorted.begin() + static_cast<long>(0.02 * (clip.num_frames - 1));
    std::nth_element(sorted.begin(), nth, sorted.end());
    const double floor = *nth;
    for (int f = 0; f < clip.num_frames; ++f) contacts[2 * static_cast<std::size_t>(f) + side] = height[f] <= floor + threshold;
  }
  return contacts;
}

double StandingOfLeadRange(double range) {
  const double x = std::clamp((range - 10.0) / (30.0 - 10.0), 0.0, 1.0);
  return 1 - x * x * (3 - 2 * x);
}

std::vector<float> StandingOfLead(const std::vector<double>& lead) {
  const long n = static_cast<long>(lead.size());
  std::vector<float> standing(lead.size());
  for (long f = 0; f < n; ++f) {
    const auto first = lead.begin() + std::max(0L, f - kStandingReachFrames);
    const auto last = lead.begin() + std::min(n, f + kStandingReachFrames + 1);
    const auto [low, high] = std::minmax_element(first, last);
    standing[f] = static_cast<float>(StandingOfLeadRange(*high - *low));
  }
  return standing;
}

}  // namespace motionstyle
