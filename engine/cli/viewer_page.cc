#include "viewer_page.h"

#include <algorithm>
#include <cmath>
#include <string_view>
#include <utility>

#include "cli_support.h"
#include "motionstyle/feature_layout.h"
#include "viewer_assets.h"

namespace motionstyle::cli {
namespace {

// Positions go to the page in tenths of a millimetre's resolution: 0.1 cm.
constexpr double kPositionStep = 0.1;

double Rounded(double value) { return std::round(value / kPositionStep) * kPositionStep; }

// 'L', 'R' or 'C' per joint: the side of the nearest mapped left_/right_ role at or above
// the joint, 'C' when there is none (or no rig).
std::vector<char> JointSides(const Skeleton& skeleton, const std::optional<Rig>& rig) {
  std::vector<char> role_side(skeleton.num_joints(), 0);
  if (rig) {
    for (int r = 0; r < kNumRoles; ++r) {
      const int j = rig->joints[r];
      const std::string_view name = RoleName(static_cast<Role>(r));
      if (j >= 0 && name.substr(0, 5) == "left_") role_side[j] = 'L';
      if (j >= 0 && name.substr(0, 6) == "right_") role_side[j] = 'R';
    }
  }
  std::vector<char> sides(skeleton.num_joints(), 'C');
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    const int parent = skeleton.parents[j];
    sides[j] = role_side[j] != 0 ? role_side[j] : parent >= 0 ? sides[parent] : 'C';
  }
  return sides;
}

// The joints drawn: the pelvis and every joint below it, in index order (parents first).
std::vector<int> DrawnJoints(const Skeleton& skeleton, int pelvis) {
  std::vector<bool> below(skeleton.num_joints(), false);
  std::vector<int> drawn;
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    below[j] = j == pelvis || (skeleton.parents[j] >= 0 && below[skeleton.parents[j]]);
    if (below[j]) drawn.push_back(j);
  }
  return drawn;
}

// The clip's figure for the page: its points (the drawn joints, then their End Sites), the
// bones between them with their sides, and every frame's point positions, flattened.
nlohmann::json ClipJson(const ViewerClip& viewer_clip) {
  const Clip& clip = viewer_clip.clip;
  const Skeleton& skeleton = clip.skeleton;
  const int pelvis = viewer_clip.rig ? viewer_clip.rig->joint(Role::kPelvis) : FindTrajectoryJoint(skeleton);
  const std::vector<int> drawn = DrawnJoints(skeleton, pelvis);
  const std::vector<char> sides = JointSides(skeleton, viewer_clip.rig);

  std::vector<int> point_of(skeleton.num_joints(), -1);
  for (std::size_t p = 0; p < drawn.size(); ++p) point_of[drawn[p]] = static_cast<int>(p);
  std::vector<int> end_site_joints;
  for (int j : drawn)
    if (skeleton.has_end_site[j]) end_site_joints.push_back(j);
  nlohmann::json bones = nlohmann::json::array(), bone_sides = nlohmann::json::array();
  nlohmann::json bone_styles = viewer_clip.style_weight.empty() ? nlohmann::json() : nlohmann::json::array();
  auto add_bone = [&](int from, int to, int joint) {
    bones.push_back({from, to});
    bone_sides.push_back(std::string(1, sides[joint]));
    if (!viewer_clip.style_weight.empty()) bone_styles.push_back(std::round(viewer_clip.style_weight[joint] * 100) / 100);
  };
  for (int j : drawn)
    if (j != pelvis) add_bone(point_of[j], point_of[skeleton.parents[j]], j);
  for (std::size_t e = 0; e < end_site_joints.size(); ++e)
    add_bone(static_cast<int>(drawn.size() + e), point_of[end_site_joints[e]], end_site_joints[e]);

  const int n = skeleton.num_joints();
  std::vector<Quat> world_rotations(n);
  std::vector<Vec3> world_positions(n);
  std::vector<double> positions;
  positions.reserve(static_cast<std::size_t>(clip.num_frames) * (drawn.size() + end_site_joints.size()) * 3);
  auto add = [&positions](const Vec3& v) {
    for (int axis = 0; axis < 3; ++axis) positions.push_back(Rounded(v[axis]));
  };
  for (int f = 0; f < clip.num_frames; ++f) {
    ForwardKinematics(skeleton, &clip.rotations[static_cast<std::size_t>(f) * n],
                      &clip.translations[static_cast<std::size_t>(f) * n], world_rotations.data(),
                      world_positions.data());
    for (int j : drawn) add(world_positions[j]);
    for (int j : end_site_joints) add(world_positions[j] + world_rotations[j] * skeleton.end_sites[j]);
  }

  nlohmann::json time_map;  // null without one
  if (viewer_clip.time_map_source >= 0)
    time_map = {{"source", viewer_clip.time_map_source}, {"source_seconds", viewer_clip.source_seconds}};
  return {{"label", viewer_clip.label},
          {"file", viewer_clip.file},
          {"frame_rate", clip.frame_rate},
          {"num_frames", clip.num_frames},
          {"num_points", drawn.size() + end_site_joints.size()},
          {"bones", bones},
          {"sides", bone_sides},
          {"styles", bone_styles},
          {"parts", viewer_clip.parts},
          {"positions", positions},
          {"time_map", time_map}};
}

// `json` as text that can stand inside a <script> element: every '<' escaped (no
// "</script>" or "<!--" can appear), invalid UTF-8 in names replaced rather than fatal.
std::string ScriptSafeJson(const nlohmann::json& json) {
  const std::string text = json.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  std::string safe;
  safe.reserve(text.size());
  for (char c : text) {
    if (c == '<') safe += "\\u003c";
    else safe += c;
  }
  return safe;
}

// `page` with each marker (which must occur exactly once) replaced by its value; values
// are not searched for markers.
std::string FillMarkers(std::string_view page, std::vector<std::pair<std::string_view, std::string_view>> markers) {
  std::vector<std::pair<std::size_t, std::size_t>> at;  // (position in page, marker index)
  for (std::size_t m = 0; m < markers.size(); ++m) {
    const std::size_t pos = page.find(markers[m].first);
    if (pos == std::string_view::npos || page.find(markers[m].first, pos + 1) != std::string_view::npos)
      Fail("the embedded viewer page must have exactly one " + std::string(markers[m].first) + " (a build problem)");
    at.emplace_back(pos, m);
  }
  std::sort(at.begin(), at.end());
  std::string out;
  std::size_t copied = 0;
  for (const auto& [pos, m] : at) {
    out.append(page.substr(copied, pos - copied));
    out.append(markers[m].second);
    copied = pos + markers[m].first.size();
  }
  out.append(page.substr(copied));
  return out;
}

}  // namespace

std::string RenderViewerHtml(const ViewerPage& page) {
  nlohmann::json data = {{"title", page.title}, {"report", page.report}, {"clips", nlohmann::json::array()}};
  for (const ViewerClip& clip : page.clips) data["clips"].push_back(ClipJson(clip));
  const ViewerAssets& assets = EmbeddedViewerAssets();
  const std::string data_text = ScriptSafeJson(data);
  return FillMarkers(assets.page, {{"@THREE_VERSION@", assets.three_version},
                                   {"@THREE_LICENCE@", assets.three_licence},
                                   {"/*@THREE_JS@*/", assets.three_js},
                                   {"/*@ORBIT_CONTROLS_JS@*/", assets.orbit_controls},
                                   {"/*@VIEWER_DATA@*/", data_text}});
}

}  // namespace motionstyle::cli
