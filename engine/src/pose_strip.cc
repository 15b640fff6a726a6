#include "motionstyle/pose_strip.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include "absl/strings/match.h"
#include "absl/strings/str_replace.h"
#include "motionstyle/feature_layout.h"

namespace motionstyle {
namespace {

// Layout of the picture, in pixels.
constexpr double kMargin = 10;
constexpr double kLabelWidth = 140;
constexpr double kTimeTextHeight = 18;
constexpr double kRowGap = 14;
constexpr double kPoseGap = 16;

enum class Side { kLeft, kRight, kCentre };

Side SideOfName(const std::string& name) {
  for (const char* suffix : {"_L", ".L", "_l", ".l"})
    if (absl::EndsWith(name, suffix)) return Side::kLeft;
  for (const char* suffix : {"_R", ".R", "_r", ".r"})
    if (absl::EndsWith(name, suffix)) return Side::kRight;
  if (absl::StartsWith(name, "Left") || absl::StartsWith(name, "left")) return Side::kLeft;
  if (absl::StartsWith(name, "Right") || absl::StartsWith(name, "right")) return Side::kRight;
  return Side::kCentre;
}

const char* ColourOf(Side side) {
  switch (side) {
    case Side::kLeft: return "#d62728";
    case Side::kRight: return "#1f77b4";
    case Side::kCentre: break;
  }
  return "#333333";
}

// One sampled pose in the side view: (along the walk, up) per joint, in clip units, relative
// to the pelvis along the walk and to the floor (y = 0) upwards.
struct SidePose {
  int frame = 0;
  double time = 0;
  std::vector<Eigen::Vector2d> joints;
};

struct SideRow {
  std::string label;
  int pelvis = 0;          // joints before it are not drawn
  std::vector<int> bones;  // child joint of each bone drawn
  std::vector<int> parents;
  std::vector<Side> sides;
  std::vector<SidePose> poses;
};

// Times (s) of the sampled poses: every `every` frames of the first clip, over `max_frames`.
std::vector<double> SampleTimes(const std::vector<PoseStripRow>& rows, const PoseStripOptions& options) {
  std::vector<double> times;
  if (rows.empty() || options.every <= 0) return times;
  const double rate = rows.front().clip.frame_rate;
  for (int frame = 0; frame < options.max_frames; frame += options.every) times.push_back(frame / rate);
  return times;
}

// Height span (max - min Y) of the rest pose: the figure's size, whatever the length unit.
double RestHeight(const Skeleton& skeleton) {
  const std::vector<Vec3> rest = WorldPositions(RestClip(skeleton, 1, 30));
  double low = INFINITY, high = -INFINITY;
  for (const Vec3& p : rest) {
    low = std::min(low, p.y());
    high = std::max(high, p.y());
  }
  return rest.empty() ? 0 : high - low;
}

// Unit ground-plane direction of the pelvis' travel over the clip, +Z when it barely moves
// (standing still has no walking direction to look across).
Vec3 WalkingDirection(const Clip& clip, const std::vector<Vec3>& world, int pelvis) {
  const int joints = clip.num_joints();
  Vec3 travel = world[static_cast<std::size_t>(clip.num_frames - 1) * joints + pelvis] - world[pelvis];
  travel -= travel.dot(kUp) * kUp;
  if (travel.norm() < 0.1 * RestHeight(clip.skeleton) || travel.norm() == 0) return Vec3::UnitZ();
  return travel.normalized();
}

SidePose ProjectPose(const Clip& clip, const std::vector<Vec3>& world, int pelvis, const Vec3& forward, int frame) {
  const int joints = clip.num_joints();
  const Vec3* pose = &world[static_cast<std::size_t>(frame) * joints];
  SidePose out;
  out.frame = frame;
  out.time = frame / clip.frame_rate;
  for (int j = 0; j < joints; ++j)
    out.joints.emplace_back((pose[j] - pose[pelvis]).dot(forward), pose[j].dot(kUp));
  return out;
}

SideRow ProjectRow(const PoseStripRow& row, const std::vector<double>& times) {
  const Clip& clip = row.clip;
  SideRow out;
  out.label = row.label;
  if (clip.num_joints() == 0) return out;
  const int pelvis = out.pelvis = FindTrajectoryJoint(clip.skeleton);
  for (int j = pelvis + 1; j < clip.num_joints(); ++j) {
    out.bones.push_back(j);
    out.parents.push_back(clip.skeleton.parents[j]);
    out.sides.push_back(SideOfName(clip.skeleton.names[j]));
  }
  if (clip.num_frames == 0) return out;
  const std::vector<Vec3> world = WorldPositions(clip);
  const Vec3 forward = WalkingDirection(clip, world, pelvis);
  const double last_time = (clip.num_frames - 1) / clip.frame_rate;
  for (double t : times) {
    if (t > last_time + 1e-9) break;
    const int frame = std::min(clip.num_frames - 1, static_cast<int>(std::lround(t * clip.frame_rate)));
    out.poses.push_back(ProjectPose(clip, world, pelvis, forward, frame));
  }
  return out;
}

// Extent of every drawn joint of every pose of every row: the same scale and spacing serve
// them all.
struct Extent {
  double half_width = 0;  // largest |along| of any joint
  double low = INFINITY, high = -INFINITY;
  std::size_t most_poses = 0;
};

Extent MeasureExtent(const std::vector<SideRow>& rows) {
  Extent e;
  for (const SideRow& row : rows) {
    e.most_poses = std::max(e.most_poses, row.poses.size());
    for (const SidePose& pose : row.poses) {
      for (std::size_t j = row.pelvis; j < pose.joints.size(); ++j) {
        const Eigen::Vector2d& p = pose.joints[j];
        e.half_width = std::max(e.half_width, std::abs(p.x()));
        e.low = std::min(e.low, p.y());
        e.high = std::max(e.high, p.y());
      }
    }
  }
  if (!(e.high > e.low)) e.low = 0, e.high = 1;  // no poses, or a single point
  return e;
}

std::string EscapeXml(const std::string& text) {
  return absl::StrReplaceAll(text, {{"&", "&amp;"}, {"<", "&lt;"}, {">", "&gt;"}, {"\"", "&quot;"}});
}

// Where things go in the picture.
struct Geometry {
  double scale = 1;        // pixels per clip unit
  double pose_width = 0;   // pixels from one pose to the next
  double row_height = 0;   // pixels from one row to the next
  double high = 0;         // clip-unit height drawn at a row's top
  double x(std::size_t pose, double along) const {
    return kMargin + kLabelWidth + pose_width * (pose + 0.5) + along * scale;
  }
  double y(std::size_t row, double up) const { return kMargin + row_height * row + (high - up) * scale; }
};

Geometry Arrange(const Extent& extent, const PoseStripOptions& options) {
  Geometry g;
  g.scale = options.pose_height_px / (extent.high - extent.low);
  g.pose_width = 2 * extent.half_width * g.scale + kPoseGap;
  g.row_height = options.pose_height_px + kTimeTextHeight + kRowGap;
  g.high = extent.high;
  return g;
}

void DrawPose(const SideRow& row, const SidePose& pose, std::size_t r, std::size_t k, const Geometry& g,
              std::ostream& svg) {
  for (std::size_t b = 0; b < row.bones.size(); ++b) {
    const Eigen::Vector2d& a = pose.joints[row.parents[b]];
    const Eigen::Vector2d& c = pose.joints[row.bones[b]];
    svg << "<line x1=\"" << g.x(k, a.x()) << "\" y1=\"" << g.y(r, a.y()) << "\" x2=\"" << g.x(k, c.x())
        << "\" y2=\"" << g.y(r, c.y()) << "\" stroke=\"" << ColourOf(row.sides[b]) << "\"/>\n";
  }
  svg << "<text class=\"time\" x=\"" << g.x(k, 0) << "\" y=\"" << g.y(r, g.high) + g.row_height - kRowGap - 4
      << "\" text-anchor=\"middle\">f" << pose.frame << " " << std::setprecision(2) << pose.time << "s</text>\n"
      << std::setprecision(1);
}

}  // namespace

std::string RenderPoseStripSvg(const std::vector<PoseStripRow>& rows, const PoseStripOptions& options) {
  const std::vector<double> times = SampleTimes(rows, options);
  std::vector<SideRow> side_rows;
  for (const PoseStripRow& row : rows) side_rows.push_back(ProjectRow(row, times));
  const Extent extent = MeasureExtent(side_rows);
  const Geometry g = Arrange(extent, options);
  const double width = 2 * kMargin + kLabelWidth + g.pose_width * extent.most_poses;
  const double height = 2 * kMargin + g.row_height * rows.size();
  std::ostringstream svg;
  svg << std::fixed << std::setprecision(1);
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 " << width << " " << height << "\" width=\""
      << width << "\" height=\"" << height << "\" font-family=\"sans-serif\" font-size=\"12\">\n"
      << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
      << "<g stroke-width=\"2\" stroke-linecap=\"round\">\n";
  for (std::size_t r = 0; r < side_rows.size(); ++r) {
    svg << "<text class=\"label\" x=\"" << kMargin << "\" y=\"" << g.y(r, g.high) + options.pose_height_px / 2
        << "\">" << EscapeXml(side_rows[r].label) << "</text>\n";
    for (std::size_t k = 0; k < side_rows[r].poses.size(); ++k) DrawPose(side_rows[r], side_rows[r].poses[k], r, k, g, svg);
  }
  svg << "</g>\n</svg>\n";
  return svg.str();
}

}  // namespace motionstyle
