#include "motionstyle/retarget.h"

#include <algorithm>
#include <cmath>

#include "quat_pack.h"

namespace motionstyle {
namespace {

int At(const Rig& rig, Role role) { return rig.joint(role); }

// FloorHeight looks at this many frames at most, evenly spread.
constexpr int kFloorFrames = 128;

// The role a mapped joint's bone ends at: the first of these the rig maps.
std::vector<Role> BoneEnds(Role role) {
  switch (role) {
    case Role::kSpine: return {Role::kChest, Role::kNeck, Role::kHead};
    case Role::kChest: return {Role::kNeck, Role::kHead};
    case Role::kNeck: return {Role::kHead};
    case Role::kLeftClavicle: return {Role::kLeftUpperArm};
    case Role::kLeftUpperArm: return {Role::kLeftForearm};
    case Role::kLeftForearm: return {Role::kLeftHand};
    case Role::kLeftThigh: return {Role::kLeftShin};
    case Role::kLeftShin: return {Role::kLeftFoot};
    case Role::kLeftFoot: return {Role::kLeftToe};
    case Role::kRightClavicle: return {Role::kRightUpperArm};
    case Role::kRightUpperArm: return {Role::kRightForearm};
    case Role::kRightForearm: return {Role::kRightHand};
    case Role::kRightThigh: return {Role::kRightShin};
    case Role::kRightShin: return {Role::kRightFoot};
    case Role::kRightFoot: return {Role::kRightToe};
    default: return {};
  }
}

bool IsTrunk(Role role) { return role == Role::kSpine || role == Role::kChest || role == Role::kNeck; }

// The body's frame in a pose: x the hip line (right to left), y the pelvis-to-neck direction
// made orthogonal to it.
Eigen::Matrix3d BodyFrame(const RigPose& pose) {
  const Rig& rig = pose.rig;
  const int top = At(rig, Role::kNeck) >= 0 ? At(rig, Role::kNeck) : At(rig, Role::kHead);
  const Vec3 x = (pose.positions[At(rig, Role::kLeftThigh)] - pose.positions[At(rig, Role::kRightThigh)]).normalized();
  Vec3 y = pose.positions[top] - pose.positions[At(rig, Role::kPelvis)];
  y = (y - y.dot(x) * x).normalized();
  Eigen::Matrix3d frame;
  frame << x, y, x.cross(y);
  return frame;
}

// Per target joint, what it is made from.
struct Link {
  int role = -1;         // the target joint's role, or -1
  int from = -1;         // the source joint of that role, or -1
  // The bone whose direction is matched: target end joint and source end joint (for the
  // pelvis the right thigh, with the left thigh as `end`: the hip line).
  int end = -1, from_end = -1;
  int end2 = -1, from_end2 = -1;
  Quat align = Quat::Identity();  // reference-pose alignment, applied on the right
  // The target's world rotation is the source's times this: (source reference)^-1, the
  // alignment, the target's reference.
  Quat from_source = Quat::Identity();
  bool spread = false;            // an unmapped joint inside a trunk chain
  std::vector<int> between;       // target joints strictly between this one and `end`
};

// Normalised linear interpolation from q0 to q1 (on q0's side) by a: for neighbouring frames
// (a few degrees apart) slerp to within 1e-6 rad at a fraction of its cost; q0 exactly at 0.
Quat Nlerp(const Quat& q0, const Quat& q1, double a) {
  if (a == 0) return q0;
  Quat q;
  q.coeffs() = (1 - a) * q0.coeffs() + a * QuatCloseTo(q1, q0).coeffs();
  return q.normalized();
}

// Where output frame f reads `keep`'s clip: frames f0 and f1 and the fraction a between.
struct KeepSample {
  int f0, f1;
  double a;
};
KeepSample KeepSampleAt(const KeepMotion& keep, int f) {
  const Clip& k = *keep.clip;
  double t = keep.times.empty() ? f : keep.times[f] * k.frame_rate;
  t = std::clamp(t, 0.0, static_cast<double>(k.num_frames - 1));
  const int f0 = static_cast<int>(std::floor(t));
  return {f0, std::min(f0 + 1, k.num_frames - 1), t - f0};
}

}  // namespace

RigPose MakeRigPose(const Skeleton& skeleton, const Rig& rig, std::vector<Quat> local) {
  RigPose pose;
  pose.skeleton = skeleton;
  pose.rig = rig;
  pose.to_common = Quat::FromTwoVectors(rig.up_axis, Vec3::UnitY());
  pose.local = std::move(local);
  const int n = skeleton.num_joints();
  std::vector<Quat> world(n);
  std::vector<Vec3> positions(n);
  ForwardKinematics(skeleton, pose.local.data(), skeleton.offsets.data(), world.data(), positions.data());
  pose.world.resize(n);
  pose.positions.resize(n);
  for (int j = 0; j < n; ++j) {
    pose.world[j] = pose.to_common * world[j];
    pose.positions[j] = pose.to_common * positions[j];
  }
  return pose;
}

RigPose MakeRigPose(const Clip& clip, const Rig& rig) {
  const Skeleton& s = clip.skeleton;
  const int n = s.num_joints();
  RigPose rest = MakeRigPose(s, rig, std::vector<Quat>(n, Quat::Identity()));
  const Vec3& pelvis = rest.positions[At(rig, Role::kPelvis)];
  const int top = At(rig, Role::kNeck) >= 0 ? At(rig, Role::kNeck) : At(rig, Role::kHead);
  const Vec3 up = (rest.positions[top] - pelvis).normalized();
  bool stands = up.y() > 0.8;
  for (Role foot : {Role::kLeftFoot, Role::kRightFoot}) {
    const int thigh = At(rig, foot == Role::kLeftFoot ? Role::kLeftThigh : Role::kRightThigh);
    stands = stands && (rest.positions[At(rig, foot)] - rest.positions[thigh]).normalized().dot(up) < -0.8;
  }
  if (stands || clip.num_frames == 0) return rest;
  std::vector<Quat> first(clip.rotations.begin(), clip.rotations.begin() + n);
  return MakeRigPose(s, rig, std::move(first));
}

FootHeights::FootHeights(const RigPose& pose) : to_common_(pose.to_common) {
  for (Role r : {Role::kLeftFoot, Role::kRightFoot, Role::kLeftToe, Role::kRightToe})
    if (At(pose.rig, r) >= 0) feet_.push_back(At(pose.rig, r));
  // Forward kinematics of the feet and their ancestors only: not of fingers and faces.
  joints_ = WithAncestors(pose.skeleton, feet_);
  world_.resize(pose.skeleton.num_joints());
  positions_.resize(pose.skeleton.num_joints());
}

double FootHeights::Lowest(const Clip& clip, int frame) {
  FramePositions(clip, frame, joints_, world_.data(), positions_.data());
  double lowest = 1e300;
  for (int j : feet_) lowest = std::min(lowest, (to_common_ * positions_[j]).y());
  return lowest;
}

double FloorHeight(const Clip& clip, const RigPose& pose) {
  if (clip.num_frames == 0) return 0;
  FootHeights heights(pose);
  double floor = 1e300;
  // A foot stands still at its lowest for a while every step: every few frames find it.
  const int step = std::max(1, clip.num_frames / kFloorFrames);
  for (int f = 0; f < clip.num_frames; f += step) floor = std::min(floor, heights.Lowest(clip, f));
  return floor;
}

namespace {

// `clip` with every length times `cm` and the roots turned by `up`.
Clip Converted(const Clip& clip, const Quat& up, double cm) {
  Clip out = clip;
  for (Vec3& o : out.skeleton.offsets) o *= cm;
  for (Vec3& e : out.skeleton.end_sites) e *= cm;
  for (int f = 0; f < out.num_frames; ++f)
    for (int j = 0; j < out.num_joints(); ++j) {
      out.translation(f, j) *= cm;
      if (out.skeleton.parents[j] < 0) {
        out.rotation(f, j) = up * out.rotation(f, j);
        out.translation(f, j) = up * out.translation(f, j);
      }
    }
  return out;
}

}  // namespace

Clip InCommonFrame(const Clip& clip, const Rig& rig) {
  return Converted(clip, Quat::FromTwoVectors(rig.up_axis, Vec3::UnitY()), rig.cm_per_unit);
}

Clip FromCommonFrame(const Clip& clip, const Rig& rig) {
  return Converted(clip, Quat::FromTwoVectors(Vec3::UnitY(), rig.up_axis), 1 / rig.cm_per_unit);
}

Clip Retarget(const Clip& from, const RigPose& from_pose, double from_floor, const RigPose& to_pose, double to_floor,
              const KeepMotion& keep) {
  const Skeleton& ts = to_pose.skeleton;
  const Skeleton& fs = from_pose.skeleton;
  const int nt = ts.num_joints(), nf = fs.num_joints();
  const Rig& tr = to_pose.rig;
  const Rig& fr = from_pose.rig;

  // The alignment of the two reference poses: body frames, then each bone's direction.
  const Eigen::Matrix3d g_matrix = BodyFrame(from_pose) * BodyFrame(to_pose).transpose();
  const Quat g(g_matrix);
  std::vector<Link> links(nt);
  for (int r = 0; r < kNumRoles; ++r) {
    const int j = tr.joints[r];
    if (j < 0) continue;
    links[j].role = r;
    links[j].from = fr.joints[r];
  }
  for (int j = 0; j < nt; ++j) {
    Link& link = links[j];
    if (link.role < 0 || link.from < 0) continue;
    const Role role = static_cast<Role>(link.role);
    if (role == Role::kPelvis) {
      link.end = At(tr, Role::kLeftThigh), link.from_end = At(fr, Role::kLeftThigh);
      link.end2 = At(tr, Role::kRightThigh), link.from_end2 = At(fr, Role::kRightThigh);
    } else {
      // A bone of no length in either reference pose (CMU's Neck sits on Spine1) has no
      // direction: take the next role along.
      const auto has_length = [](const RigPose& p, int a, int b) {
        return (p.positions[b] - p.positions[a]).norm() > 1e-6 * p.rig.leg_length;
      };
      for (Role end : BoneEnds(role))
        if (At(tr, end) >= 0 && At(fr, end) >= 0 && has_length(to_pose, j, At(tr, end)) &&
            has_length(from_pose, link.from, At(fr, end))) {
          link.end = At(tr, end), link.from_end = At(fr, end);
          break;
        }
    }
    // Alignments chain down the limbs: a joint starts from the alignment of the nearest
    // mapped joint above it (the body's for the pelvis), and one with a bone adds the least
    // turn that lays that bone on the source's. A hand, the head or a toe (no bone) thus
    // stays on its limb as in the reference pose, and twist carries down a chain.
    Quat base = g;
    for (int k = ts.parents[j]; k >= 0; k = ts.parents[k])
      if (links[k].from >= 0) {
        base = links[k].align;
        break;
      }
    link.align = base;
    if (link.end >= 0) {
      const auto vec = [](const RigPose& p, int a, int b, int b2) {
        return b2 >= 0 ? Vec3(p.positions[b] - p.positions[b2]) : Vec3(p.positions[b] - p.positions[a]);
      };
      const Vec3 a = base * vec(to_pose, j, link.end, link.end2);
      const Vec3 b = vec(from_pose, link.from, link.from_end, link.from_end2);
      link.align = Quat::FromTwoVectors(a, b) * base;
    }
    if (link.end >= 0) {
      for (int k = ts.parents[link.end]; k != j && k >= 0; k = ts.parents[k]) link.between.push_back(k);
      std::reverse(link.between.begin(), link.between.end());
    }
    if (IsTrunk(role) && link.end >= 0 && links[link.end].from >= 0)
      for (int k : link.between)
        if (links[k].role < 0) links[k].spread = true;
  }
  const int pelvis = At(tr, Role::kPelvis);
  std::vector<bool> above_pelvis(nt, false);
  for (int k = ts.parents[pelvis]; k >= 0; k = ts.parents[k]) above_pelvis[k] = true;
  Vec3 ancestors_offset = Vec3::Zero();
  for (int k = ts.parents[pelvis]; k >= 0; k = ts.parents[k]) ancestors_offset += ts.offsets[k];
  // World rotations are needed where a mapped joint lies at or below: not for fingers.
  std::vector<bool> needs_world(nt, false);
  for (int j = 0; j < nt; ++j)
    if (links[j].role >= 0)
      for (int k = j; k >= 0 && !needs_world[k]; k = ts.parents[k]) needs_world[k] = true;
  for (int j = 0; j < nt; ++j)
    if (links[j].from >= 0)
      links[j].from_source = from_pose.world[links[j].from].conjugate() * links[j].align * to_pose.world[j];
  const bool from_is_common = from_pose.to_common.w() == 1;
  // The source joints read (mapped ones and their ancestors): FK of those alone.
  std::vector<int> read;
  for (const Link& link : links) read.insert(read.end(), {link.from, link.from_end, link.from_end2});
  const std::vector<int> from_joints = WithAncestors(fs, read);
  // Joints whose motion is kept from `keep` (or the reference pose): what no role maps.
  // Those with a mapped joint below (CMU's LHipJoint) are part of the packed arithmetic; the
  // rest (fingers, faces, twist bones: most of a large rig) nothing else reads, so they are
  // set frame by frame after it, straight from `keep`'s contiguous rows.
  std::vector<int> kept, kept_leaves;
  std::vector<bool> packed(nt, true);
  for (int j = 0; j < nt; ++j)
    if (links[j].role < 0 && !above_pelvis[j] && !links[j].spread) {
      (needs_world[j] ? kept : kept_leaves).push_back(j);
      packed[j] = needs_world[j];
    }
  const double scale = tr.leg_length / fr.leg_length;
  const Quat to_file = to_pose.to_common.conjugate();

  const bool keeps = keep.clip != nullptr && keep.clip->num_frames > 0;
  // Every entry is written below (packed joints from the packs, the others after them), so
  // the output starts unfilled: Eigen's default constructors leave the values as they are.
  Clip out;
  out.skeleton = ts;
  out.frame_rate = from.frame_rate;
  out.num_frames = from.num_frames;
  out.rotations.resize(static_cast<std::size_t>(from.num_frames) * nt);
  out.translations.resize(out.rotations.size());
  // Eight frames at a time, one per lane (quat_pack.h); the last group repeats the clip's
  // last frame in its spare lanes and stores only the real ones.
  using pack::kLanes, pack::Lanes, pack::Mask, pack::QuatPack, pack::Vec3Pack;
  const QuatPack from_to_common = QuatPack::All(from_pose.to_common);
  std::vector<QuatPack> fw(nf), tw(nt), desired(nt), local(nt);
  std::vector<Vec3Pack> fp(nf), translation(nt);
  int frame[kLanes], k0[kLanes], k1[kLanes];
  for (int first = 0; first < from.num_frames; first += kLanes) {
    const int lanes = std::min(kLanes, from.num_frames - first);
    for (int l = 0; l < kLanes; ++l) frame[l] = first + std::min(l, lanes - 1);
    // Forward kinematics of the source joints read, in the common frame.
    for (int j : from_joints) {
      QuatPack r;
      Vec3Pack t;
      for (int l = 0; l < kLanes; ++l) r.Set(l, from.rotation(frame[l], j)), t.Set(l, from.translation(frame[l], j));
      const int parent = fs.parents[j];
      if (parent < 0) {
        fw[j] = r, fp[j] = t;
      } else {
        fw[j] = fw[parent] * r;
        fp[j] = fp[parent] + fw[parent] * t;
      }
    }
    if (!from_is_common)
      for (int j : from_joints) {
        fw[j] = from_to_common * fw[j];
        fp[j] = from_to_common * fp[j];
      }
    // The target's own motion for the joints no role maps: kept, or the reference pose.
    for (int j = 0; j < nt; ++j)
      if (packed[j]) {
        local[j] = QuatPack::All(to_pose.local[j]);
        translation[j] = Vec3Pack::All(ts.offsets[j]);
      }
    if (keeps && !kept.empty()) {
      const Clip& k = *keep.clip;
      Lanes a;
      for (int l = 0; l < kLanes; ++l) {
        const KeepSample sample = KeepSampleAt(keep, frame[l]);
        k0[l] = sample.f0, k1[l] = sample.f1, a[l] = sample.a;
      }
      for (int j : kept) {
        QuatPack q0, q1;
        Vec3Pack t0, t1;
        for (int l = 0; l < kLanes; ++l) {
          q0.Set(l, k.rotation(k0[l], j)), q1.Set(l, k.rotation(k1[l], j));
          t0.Set(l, k.translation(k0[l], j)), t1.Set(l, k.translation(k1[l], j));
        }
        local[j] = pack::Nlerp(q0, q1, a);  // as Nlerp above, per lane
        translation[j] = {(1 - a) * t0.x + a * t1.x, (1 - a) * t0.y + a * t1.y, (1 - a) * t0.z + a * t1.z};
      }
    }
    for (int j = 0; j < nt; ++j) {
      if (links[j].from >= 0) desired[j] = fw[links[j].from] * QuatPack::All(links[j].from_source);
      if (above_pelvis[j]) local[j] = QuatPack::All(Quat::Identity());
    }
    // The pelvis: the source's position, scaled about the floor, in the target's file frame.
    Vec3Pack p = fp[At(fr, Role::kPelvis)];
    p.x *= scale;
    p.y = scale * (p.y - from_floor) + to_floor;
    p.z *= scale;
    translation[pelvis] = QuatPack::All(to_file) * p - Vec3Pack::All(ancestors_offset);

    // Position of `end` in `j`'s frame through the joints between them, as set so far.
    const auto in_frame_of = [&](int j, int end) {
      Vec3Pack v = translation[end];
      for (int k = ts.parents[end]; k != j; k = ts.parents[k]) v = translation[k] + local[k] * v;
      return v;
    };
    const QuatPack to_common = QuatPack::All(to_pose.to_common);
    for (int j = 0; j < nt; ++j) {
      const int parent = ts.parents[j];
      const QuatPack& parent_world = parent >= 0 ? tw[parent] : to_common;
      const Link& link = links[j];
      if (link.role >= 0 && link.from >= 0) {
        QuatPack w = desired[j];
        if (link.end >= 0) {
          // Unmapped trunk joints up to the bone's end share the turn from here to there.
          const std::vector<int>& between = link.between;
          if (IsTrunk(static_cast<Role>(link.role)) && !between.empty() && links[link.end].from >= 0) {
            const QuatPack dj = w * QuatPack::All(to_pose.world[j].conjugate());
            const QuatPack de = pack::CloseTo(desired[link.end] * QuatPack::All(to_pose.world[link.end].conjugate()), dj);
            QuatPack previous = w;
            for (std::size_t i = 0; i < between.size(); ++i) {
              const int k = between[i];
              const double t = static_cast<double>(i + 1) / (between.size() + 1);
              const QuatPack dk = pack::Nlerp(dj, de, Lanes::Constant(t));  // a share of the turn
              const QuatPack wk = dk * QuatPack::All(to_pose.world[k]);
              local[k] = (previous.Conjugate() * wk).Normalized();
              previous = wk;
            }
          }
          Vec3Pack v = in_frame_of(j, link.end);
          Vec3Pack target = fp[link.from_end] - fp[link.from];
          if (link.end2 >= 0) v = v - in_frame_of(j, link.end2), target = fp[link.from_end] - fp[link.from_end2];
          const Mask turns = v.SquaredNorm() > 0 && target.SquaredNorm() > 0;
          if (turns.any()) w = pack::Select(turns, pack::LeastRotation(w * v, target) * w, w);
        }
        // Products of unit quaternions: no normalisation needed (drift stays at rounding).
        tw[j] = w;
        local[j] = parent_world.Conjugate() * w;
      } else if (needs_world[j]) {
        tw[j] = parent_world * local[j];
      }
    }
    for (int l = 0; l < lanes; ++l)
      for (int j = 0; j < nt; ++j)
        if (packed[j]) {
          out.rotation(first + l, j) = local[j].Get(l);
          out.translation(first + l, j) = translation[j].Get(l);
        }
  }
  for (int f = 0; f < from.num_frames; ++f) {
    if (!keeps) {
      for (int j : kept_leaves) out.rotation(f, j) = to_pose.local[j], out.translation(f, j) = ts.offsets[j];
      continue;
    }
    const Clip& k = *keep.clip;
    const auto [f0, f1, a] = KeepSampleAt(keep, f);
    for (int j : kept_leaves) {
      out.rotation(f, j) = Nlerp(k.rotation(f0, j), k.rotation(f1, j), a);
      out.translation(f, j) = (1 - a) * k.translation(f0, j) + a * k.translation(f1, j);
    }
  }
  return out;
}

}  // namespace motionstyle
