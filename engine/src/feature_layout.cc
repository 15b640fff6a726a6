#include "motionstyle/feature_layout.h"

#include <Eigen/Eigenvalues>
#include <cctype>

#include "absl/strings/str_cat.h"

namespace motionstyle {
namespace {

// Names a left/right convention would give the other side of `name`, most specific first.
std::vector<std::string> SwappedNames(const std::string& name) {
  std::vector<std::string> out;
  auto replace_suffix = [&](const std::string& from, const std::string& to) {
    if (name.size() > from.size() && name.compare(name.size() - from.size(), from.size(), from) == 0)
      out.push_back(name.substr(0, name.size() - from.size()) + to);
  };
  for (const auto& [l, r] : std::vector<std::pair<std::string, std::string>>{
           {"_L", "_R"}, {"_l", "_r"}, {".L", ".R"}, {".l", ".r"}, {"Left", "Right"}, {"left", "right"}}) {
    replace_suffix(l, r);
    replace_suffix(r, l);
  }
  auto replace_word = [&](const std::string& from, const std::string& to) {
    const auto at = name.find(from);
    if (at != std::string::npos) out.push_back(name.substr(0, at) + to + name.substr(at + from.size()));
  };
  replace_word("Left", "Right");
  replace_word("Right", "Left");
  replace_word("left", "right");
  replace_word("right", "left");
  // "LHipJoint" / "RHipJoint", "l_hip" / "r_hip".
  if (name.size() > 1 && (name[0] == 'L' || name[0] == 'R') && std::isupper(static_cast<unsigned char>(name[1])))
    out.push_back(std::string(1, name[0] == 'L' ? 'R' : 'L') + name.substr(1));
  if (name.size() > 2 && (name[0] == 'l' || name[0] == 'r') && name[1] == '_')
    out.push_back(std::string(1, name[0] == 'l' ? 'r' : 'l') + name.substr(1));
  return out;
}

// True when `name` is the left one of a pair found by SwappedNames.
bool IsLeftName(const std::string& name, const std::string& partner) {
  for (const char* marker : {"_L", "_l", ".L", ".l", "Left", "left"}) {
    if (name.find(marker) != std::string::npos && partner.find(marker) == std::string::npos) return true;
  }
  if (name.size() > 1 && (name[0] == 'L' || name[0] == 'l') && partner[0] != name[0]) return true;
  return false;
}

bool IsAncestor(const Skeleton& skeleton, int ancestor, int j) {
  for (int p = skeleton.parents[j]; p >= 0; p = skeleton.parents[p])
    if (p == ancestor) return true;
  return false;
}

// Rest position of `j` in the frame of `base` (an ancestor of j): sum of offsets along the way.
Vec3 RestPositionBelow(const Skeleton& skeleton, int base, int j) {
  Vec3 p = Vec3::Zero();
  for (; j != base; j = skeleton.parents[j]) p += skeleton.offsets[j];
  return p;
}

// The hips' left direction: from the right to the left joint of the nearest mirrored pair
// below the trajectory joint (breadth first), at rest.
Vec3 FindLateralAxis(const Skeleton& skeleton, int trajectory, const std::vector<int>& partner) {
  std::vector<int> queue = skeleton.Children(trajectory);
  for (std::size_t i = 0; i < queue.size(); ++i) {
    const int j = queue[i];
    const int m = partner[j];
    if (m != j && IsLeftName(skeleton.names[j], skeleton.names[m])) {
      const Vec3 lateral = RestPositionBelow(skeleton, trajectory, j) - RestPositionBelow(skeleton, trajectory, m);
      if (lateral.norm() > 1e-9) return lateral.normalized();
    }
    for (int c : skeleton.Children(j)) queue.push_back(c);
  }
  return Vec3::UnitX();  // no pair: assume the pelvis' local X points left
}

}  // namespace

int FindTrajectoryJoint(const Skeleton& skeleton) {
  int j = 0;
  while (true) {
    const auto children = skeleton.Children(j);
    if (children.size() != 1) return j;
    j = children[0];
  }
}

absl::StatusOr<FeatureLayout> MakeFeatureLayout(
    const Skeleton& skeleton, double frame_rate,
    const std::vector<std::pair<std::string, std::string>>& mirror_names) {
  if (skeleton.num_joints() == 0) return absl::InvalidArgumentError("skeleton has no joints");
  if (!(frame_rate > 0)) return absl::InvalidArgumentError(absl::StrCat("frame rate must be > 0, got ", frame_rate));
  FeatureLayout layout;
  layout.skeleton = skeleton;
  layout.frame_rate = frame_rate;
  layout.trajectory_joint = FindTrajectoryJoint(skeleton);
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    if (j == layout.trajectory_joint || IsAncestor(skeleton, layout.trajectory_joint, j))
      layout.rotating_joints.push_back(j);
  }
  layout.reference.assign(layout.rotating_joints.size(), Quat::Identity());

  const int n = skeleton.num_joints();
  layout.mirror_partner.resize(n);
  for (int j = 0; j < n; ++j) layout.mirror_partner[j] = j;
  if (!mirror_names.empty()) {
    for (const auto& [a, b] : mirror_names) {
      const int ja = skeleton.Find(a), jb = skeleton.Find(b);
      if (ja < 0 || jb < 0)
        return absl::InvalidArgumentError(absl::StrCat("mirror pair '", a, "'/'", b, "': joint '", ja < 0 ? a : b,
                                                       "' is not in the skeleton"));
      layout.mirror_partner[ja] = jb;
      layout.mirror_partner[jb] = ja;
    }
  } else {
    for (int j = 0; j < n; ++j) {
      for (const auto& other : SwappedNames(skeleton.names[j])) {
        const int m = skeleton.Find(other);
        if (m >= 0 && m != j) {
          layout.mirror_partner[j] = m;
          break;
        }
      }
    }
  }
  for (int j = 0; j < n; ++j) {
    const int m = layout.mirror_partner[j];
    if (layout.mirror_partner[m] != j)
      return absl::InvalidArgumentError(absl::StrCat("mirror pairs disagree: '", skeleton.names[j], "' pairs with '",
                                                     skeleton.names[m], "', which pairs with '",
                                                     skeleton.names[layout.mirror_partner[m]], "'"));
    const int p = skeleton.parents[j], pm = skeleton.parents[m];
    if ((p < 0) != (pm < 0) || (p >= 0 && layout.mirror_partner[p] != pm))
      return absl::InvalidArgumentError(absl::StrCat("mirror pair '", skeleton.names[j], "'/'", skeleton.names[m],
                                                     "': their parents are not a mirror pair"));
  }
  layout.lateral_axis = FindLateralAxis(skeleton, layout.trajectory_joint, layout.mirror_partner);
  return layout;
}

Clip FoldTrajectoryAncestors(const FeatureLayout& layout, const Clip& clip) {
  const int t = layout.trajectory_joint;
  if (t == 0) return clip;
  Clip out = clip;
  std::vector<int> chain;  // root ... parent of t
  for (int p = clip.skeleton.parents[t]; p >= 0; p = clip.skeleton.parents[p]) chain.insert(chain.begin(), p);
  for (int f = 0; f < clip.num_frames; ++f) {
    Quat rotation = Quat::Identity();
    Vec3 position = Vec3::Zero();
    Vec3 rest_position = Vec3::Zero();
    for (int j : chain) {
      position += rotation * clip.translation(f, j);
      rotation = rotation * clip.rotation(f, j);
      rest_position += clip.skeleton.offsets[j];
      out.rotation(f, j) = Quat::Identity();
      out.translation(f, j) = clip.skeleton.offsets[j];
    }
    // World transform of t, then expressed below ancestors at rest (identity, offsets).
    const Vec3 world_position = position + rotation * clip.translation(f, t);
    const Quat world_rotation = (rotation * clip.rotation(f, t)).normalized();
    out.rotation(f, t) = world_rotation;
    out.translation(f, t) = world_position - rest_position;
  }
  return out;
}

double HeadingOf(const FeatureLayout& layout, const Quat& world_rotation) {
  const Vec3 left = world_rotation * layout.lateral_axis;
  const Vec3 forward = left.cross(kUp);
  return std::atan2(forward.x(), forward.z());
}

void FitReference(const std::vector<const Clip*>& clips, FeatureLayout* layout) {
  const std::size_t r = layout->rotating_joints.size();
  std::vector<Eigen::Matrix4d> scatter(r, Eigen::Matrix4d::Zero());
  for (const Clip* clip : clips) {
    const Clip folded = FoldTrajectoryAncestors(*layout, *clip);
    for (int f = 0; f < folded.num_frames; ++f) {
      for (std::size_t i = 0; i < r; ++i) {
        const int j = layout->rotating_joints[i];
        Quat q = folded.rotation(f, j);
        if (j == layout->trajectory_joint)
          q = QuatFromAxisAngle(kUp, -HeadingOf(*layout, q)) * q;
        const Eigen::Vector4d v = q.coeffs();
        scatter[i] += v * v.transpose();  // q and -q contribute alike
      }
    }
  }
  for (std::size_t i = 0; i < r; ++i) {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> solver(scatter[i]);
    Eigen::Vector4d v = solver.eigenvectors().col(3);  // largest eigenvalue last
    if (v[3] < 0) v = -v;                               // coeffs() is (x, y, z, w)
    layout->reference[i] = scatter[i].isZero() ? Quat::Identity() : Quat(v[3], v[0], v[1], v[2]).normalized();
  }
}

Vec3 TrajectoryAncestorsOffset(const FeatureLayout& layout) {
  Vec3 offset = Vec3::Zero();
  for (int p = layout.skeleton.parents[layout.trajectory_joint]; p >= 0; p = layout.skeleton.parents[p])
    offset += layout.skeleton.offsets[p];
  return offset;
}

std::string DescribeSkeletonMismatch(const FeatureLayout& layout, const Skeleton& skeleton) {
  const Skeleton& want = layout.skeleton;
  // Any parent index: the skeleton may come from a request not yet checked (the request
  // fuzzer found one whose parent index lay past the joints).
  auto describe = [](const Skeleton& s, int j) {
    const int p = s.parents[j];
    const std::string parent = p < 0                ? std::string("none")
                               : p < s.num_joints() ? "'" + s.names[p] + "'"
                                                    : absl::StrCat("index ", p, ", past the joints");
    return absl::StrCat("'", s.names[j], "' (parent ", parent, ")");
  };
  std::string out;
  const int common = std::min(want.num_joints(), skeleton.num_joints());
  int listed = 0;
  for (int j = 0; j < common && listed < 8; ++j) {
    const bool same_parent = want.parents[j] == skeleton.parents[j];
    if (want.names[j] != skeleton.names[j] || !same_parent) {
      absl::StrAppend(&out, out.empty() ? "" : "; ", "joint ", j, ": expected ", describe(want, j), ", got ",
                      describe(skeleton, j));
      ++listed;
    }
  }
  if (want.num_joints() != skeleton.num_joints())
    absl::StrAppend(&out, out.empty() ? "" : "; ", "expected ", want.num_joints(), " joints, got ",
                    skeleton.num_joints());
  return out;
}

Bvh DefaultChannelLayout(const FeatureLayout& layout) {
  const Skeleton& skeleton = layout.skeleton;
  std::vector<bool> positioned(skeleton.num_joints(), false);
  for (int j = layout.trajectory_joint; j >= 0; j = skeleton.parents[j]) positioned[j] = true;
  return ZxyBvhLayout(skeleton, positioned, layout.frame_rate);
}

}  // namespace motionstyle
