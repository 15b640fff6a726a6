#include "motionstyle/foot_contact_cleanup.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>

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

// One contact of one foot: frames [start, end), `end` growing while it is open (its last
// known frame is in contact). The anchor is fixed when the contact is first needed.
struct Contact {
  long start = 0, end = 0;
  bool open = true;
  bool anchored = false;
  Vec3 anchor = Vec3::Zero();
};

}  // namespace

struct FootCleaner::State {
  const FeatureLayout* layout = nullptr;
  FootCleanupOptions options;
  int lookahead = kWholeClip;
  FootJoints feet;
  Leg legs[2];
  std::vector<int> foot_chain;     // the feet and their ancestors: the FK needed to place them
  std::vector<int> leg_chain[2];   // a leg's joints and the trajectory joint, with ancestors
  long pushed = 0, emitted = 0, flagged = 0;
  std::deque<FramePose> pending;  // frames [emitted, pushed)
  // Frames [kept, pushed): their weights and the feet's input positions (kept trails emitted
  // by the correction's smoothing reach).
  long kept = 0;
  std::deque<double> weight;
  std::deque<std::array<Vec3, 2>> foot_position;
  // Frames [height_begin, pushed): the feet's heights, for the floor, in order and sorted (so
  // the percentile costs no sort per frame).
  long height_begin = 0;
  std::deque<double> height[2];
  std::vector<double> sorted_height[2];
  std::deque<Contact> contacts[2];  // by start; dropped once no frame to come can need them
  std::vector<Quat> world_rotation;  // FK scratch, a value per joint
  std::vector<Vec3> world_position;
};

namespace {

// Reads the contacts of every frame pushed since the last call, against each foot's floor
// over the heights held now (FootContacts's rule, on these frames).
void ReadContacts(FootCleaner::State& s) {
  if (s.flagged == s.pushed) return;
  for (int side = 0; side < 2; ++side) {
    const std::deque<double>& height = s.height[side];
    const std::vector<double>& sorted = s.sorted_height[side];
    const double floor = sorted[static_cast<std::size_t>(0.02 * (sorted.size() - 1))];
    std::deque<Contact>& contacts = s.contacts[side];
    for (long k = s.flagged; k < s.pushed; ++k) {
      const bool down = height[k - s.height_begin] <= floor + s.options.contact_threshold;
      const bool extends = !contacts.empty() && contacts.back().open;
      if (down && extends) contacts.back().end = k + 1;
      else if (down) contacts.push_back({k, k + 1});
      else if (extends) contacts.back().open = false;
    }
  }
  s.flagged = s.pushed;
}

// Frames of the correction's smoothing on either side of a frame.
int ShiftReach(const FootCleanupOptions& o) {
  return o.smoothing_frames > 0 ? static_cast<int>(std::ceil(2 * o.smoothing_frames)) : 0;
}

// The horizontal correction frame `f` (kept: its foot position and weight are held) gets on
// `side`, before smoothing. Inside a contact the pull is `strength`; it fades in over the
// `ramp_frames` before the contact and out over the `release_frames` after it (a smoothstep
// each way), so the leg eases onto and off its anchor; where two contacts' fades meet, the
// stronger pull wins.
Vec3 ShiftAt(FootCleaner::State& s, long f, int side) {
  const FootCleanupOptions& o = s.options;
  Vec3 shift = Vec3::Zero();
  double best = 0;
  for (Contact& c : s.contacts[side]) {
    if (c.start - o.ramp_frames > f) break;
    if (f >= c.end + o.release_frames || c.end - c.start < o.min_contact_frames) continue;
    if (!c.anchored) {
      // Where the foot landed: the middle of the contact's first min_contact_frames frames
      // (known as soon as the contact is, so a stream anchors where offline does).
      const long landing = std::max(1, o.min_contact_frames);
      c.anchor = s.foot_position[c.start + (landing - 1) / 2 - s.kept][side];
      c.anchored = true;
    }
    const long outside = f < c.start ? c.start - f : f >= c.end ? f - c.end + 1 : 0;
    const double t = 1.0 - outside / ((f < c.start ? o.ramp_frames : o.release_frames) + 1.0);
    const double w = o.strength * t * t * (3 - 2 * t) * s.weight[f - s.kept];  // smoothstep: no kink
    if (w <= best) continue;
    Vec3 d = c.anchor - s.foot_position[f - s.kept][side];
    d.y() = 0;
    // Capped rather than cut off, so the pull stays continuous as the distance grows.
    if (d.norm() > o.max_correction) d *= o.max_correction / d.norm();
    shift = w * d;
    best = w;
  }
  return shift;
}

// Cleans and hands out the oldest frame held.
void EmitOne(FootCleaner::State& s, std::vector<FramePose>* out) {
  const FootCleanupOptions& o = s.options;
  const FeatureLayout& layout = *s.layout;
  const long g = s.emitted;
  const int reach = ShiftReach(o);
  FramePose pose = std::move(s.pending.front());
  Vec3 shift[2] = {Vec3::Zero(), Vec3::Zero()};
  for (int side = 0; side < 2; ++side) {
    if (s.legs[side].hip < 0) continue;
    if (reach == 0) {
      shift[side] = ShiftAt(s, g, side);
      continue;
    }
    // Gaussian over the frames held on either side (the first and last frames have fewer).
    double total = 0;
    for (long f = std::max(s.kept, g - reach); f <= std::min(s.pushed - 1, g + reach); ++f) {
      const double k = static_cast<double>(f - g), w = std::exp(-0.5 * k * k / (o.smoothing_frames * o.smoothing_frames));
      shift[side] += w * ShiftAt(s, f, side);
      total += w;
    }
    shift[side] /= total;
  }
  for (int side = 0; side < 2; ++side) {
    const Vec3& d = shift[side];
    const Leg& leg = s.legs[side];
    if (d.squaredNorm() < 1e-12) continue;
    Quat* rotation = pose.rotations.data();
    ForwardKinematics(layout.skeleton, s.leg_chain[side], rotation, pose.translations.data(), s.world_rotation.data(),
                      s.world_position.data());
    const Quat ankle_world = s.world_rotation[leg.ankle];
    const double heading = HeadingOf(layout, s.world_rotation[layout.trajectory_joint]);
    const Vec3 forward(std::sin(heading), 0, std::cos(heading));
    const Vec3 target = s.world_position[leg.ankle] + d;
    if (leg.hinge.squaredNorm() > 0)
      SolveHinge(leg, target, s.world_rotation, s.world_position, &rotation[leg.hip], &rotation[leg.knee]);
    else
      SolveTwoBone(leg, target, forward, s.world_rotation, s.world_position, &rotation[leg.hip], &rotation[leg.knee]);
    // Keep the ankle's world orientation, so the foot below it moves rigidly with the ankle.
    ForwardKinematics(layout.skeleton, s.leg_chain[side], rotation, pose.translations.data(), s.world_rotation.data(),
                      s.world_position.data());
    rotation[leg.ankle] = (s.world_rotation[leg.knee].conjugate() * ankle_world).normalized();
  }
  out->push_back(std::move(pose));
  s.pending.pop_front();
  ++s.emitted;
  for (; s.kept < s.emitted - reach; ++s.kept) {
    s.weight.pop_front();
    s.foot_position.pop_front();
  }
  for (auto& contacts : s.contacts)
    while (!contacts.empty() && !contacts.front().open && contacts.front().end + std::max(o.ramp_frames, o.release_frames) <= s.kept)
      contacts.pop_front();
  for (; s.height_begin < s.emitted - FootCleaner::kFloorHistoryFrames; ++s.height_begin)
    for (int side = 0; side < 2; ++side) {
      std::vector<double>& sorted = s.sorted_height[side];
      sorted.erase(std::lower_bound(sorted.begin(), sorted.end(), s.height[side].front()));
      s.height[side].pop_front();
    }
}

}  // namespace

int FootCleaner::MinLookahead(const FootCleanupOptions& options) {
  return std::max(0, options.ramp_frames) + std::max(1, options.min_contact_frames) + ShiftReach(options);
}

FootCleaner::FootCleaner(const FeatureLayout& layout, const FootCleanupOptions& options, int lookahead)
    : state_(std::make_unique<State>()) {
  State& s = *state_;
  s.layout = &layout;
  s.options = options;
  s.lookahead = lookahead == kWholeClip ? kWholeClip : std::max(lookahead, MinLookahead(options));
  s.feet = FindFeet(layout);
  if (s.feet.ok()) {
    s.legs[0] = FindLeg(layout, s.feet.left);
    s.legs[1] = FindLeg(layout, s.feet.right);
    s.foot_chain = WithAncestors(layout.skeleton, {s.feet.left, s.feet.right});
    for (int side = 0; side < 2; ++side) {
      const Leg& leg = s.legs[side];
      s.leg_chain[side] = WithAncestors(layout.skeleton, {leg.hip, leg.knee, leg.ankle, layout.trajectory_joint});
    }
  }
  s.world_rotation.resize(layout.skeleton.num_joints());
  s.world_position.resize(layout.skeleton.num_joints());
}

FootCleaner::~FootCleaner() = default;
FootCleaner::FootCleaner(FootCleaner&&) noexcept = default;
FootCleaner& FootCleaner::operator=(FootCleaner&&) noexcept = default;

void FootCleaner::Push(FramePose pose, double weight, std::vector<FramePose>* out) {
  State& s = *state_;
  if (!s.feet.ok()) {  // nothing to clean: no reason to wait
    out->push_back(std::move(pose));
    ++s.pushed;
    ++s.emitted;
    return;
  }
  ForwardKinematics(s.layout->skeleton, s.foot_chain, pose.rotations.data(), pose.translations.data(),
                    s.world_rotation.data(), s.world_position.data());
  const std::array<Vec3, 2> feet = {s.world_position[s.feet.left], s.world_position[s.feet.right]};
  for (int side = 0; side < 2; ++side) {
    const double h = feet[side].dot(kUp);
    s.height[side].push_back(h);
    std::vector<double>& sorted = s.sorted_height[side];
    sorted.insert(std::upper_bound(sorted.begin(), sorted.end(), h), h);
  }
  s.foot_position.push_back(feet);
  s.pending.push_back(std::move(pose));
  s.weight.push_back(weight);
  ++s.pushed;
  if (s.lookahead == kWholeClip) return;
  while (s.pushed - s.emitted > s.lookahead) {
    ReadContacts(s);
    EmitOne(s, out);
  }
}

void FootCleaner::Finish(std::vector<FramePose>* out) {
  State& s = *state_;
  ReadContacts(s);
  for (auto& contacts : s.contacts)
    if (!contacts.empty()) contacts.back().open = false;
  while (!s.pending.empty()) EmitOne(s, out);
}

int FootCleaner::lookahead() const { return state_->lookahead; }

std::size_t FootCleaner::MemoryBytes() const {
  const State& s = *state_;
  const std::size_t joints = s.layout->skeleton.num_joints();
  return sizeof(State) + s.pending.size() * (joints * (sizeof(Quat) + sizeof(Vec3)) + sizeof(double) + 2 * sizeof(Vec3)) +
         2 * (s.height[0].size() + s.height[1].size()) * sizeof(double) +
         (s.contacts[0].size() + s.contacts[1].size()) * sizeof(Contact) + joints * (sizeof(Quat) + sizeof(Vec3));
}

Clip CleanUpFootContacts(const FeatureLayout& layout, const Clip& clip, const FootCleanupOptions& options,
                         const std::vector<double>& weight) {
  if (!FindFeet(layout).ok() || clip.num_frames == 0) return clip;
  const int joints = clip.num_joints();
  FootCleaner cleaner(layout, options, FootCleaner::kWholeClip);
  std::vector<FramePose> poses;
  for (int f = 0; f < clip.num_frames; ++f) {
    const std::size_t row = static_cast<std::size_t>(f) * joints;
    FramePose pose{{clip.rotations.begin() + row, clip.rotations.begin() + row + joints},
                   {clip.translations.begin() + row, clip.translations.begin() + row + joints}};
    cleaner.Push(std::move(pose), weight.empty() ? 1.0 : weight[f], &poses);
  }
  cleaner.Finish(&poses);
  Clip out = clip;
  for (int f = 0; f < clip.num_frames; ++f)
    std::copy(poses[f].rotations.begin(), poses[f].rotations.end(), out.rotations.begin() + static_cast<std::size_t>(f) * joints);
  return out;
}

}  // namespace motionstyle
