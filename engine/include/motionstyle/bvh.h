// BVH motion files as animators export them: the hierarchy and the raw channel values.
//
// This layer keeps the file's own numbers (channel order, Euler angles in degrees) so that
// reading and writing a file round-trips; clip.h turns it into rotations.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace motionstyle {

// One BVH channel. Positions are in the file's length unit, rotations in degrees.
enum class Channel { kXposition, kYposition, kZposition, kXrotation, kYrotation, kZrotation };

// "Xposition", "Zrotation", ...: the names BVH files use.
std::string_view ChannelName(Channel channel);

// Xrotation, Yrotation or Zrotation.
inline bool IsRotation(Channel channel) {
  return channel == Channel::kXrotation || channel == Channel::kYrotation || channel == Channel::kZrotation;
}

struct BvhJoint {
  std::string name;
  int parent = -1;                    // index into Bvh::joints; -1 for the root
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  std::vector<Channel> channels;      // in file order (any order, any subset)
  bool has_end_site = false;          // an "End Site" block closes this joint
  Eigen::Vector3d end_site_offset = Eigen::Vector3d::Zero();
};

using MotionMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct Bvh {
  std::vector<BvhJoint> joints;       // depth-first file order: a parent precedes its children
  double frame_time = 0;              // seconds per frame, > 0
  MotionMatrix motion;                // frames x (sum of channels), in file order
  // What the reader accepted but a person should hear about, one message each, in the
  // error format ("<source>:<line>: ..."): whole motion lines past the announced Frames:.
  std::vector<std::string> warnings;

  int num_frames() const { return static_cast<int>(motion.rows()); }
  int num_channels() const { return static_cast<int>(motion.cols()); }
  // Column of joint `joint`'s first channel in `motion`; `joint` in [0, joints.size()].
  // Sums the channels of the joints before it, so cache it in loops over frames.
  int first_channel(int joint) const;
};

// What the reader accepts. Going over a limit is an error that names the limit, never an
// allocation that takes the machine down.
struct BvhLimits {
  std::size_t max_bytes = std::size_t{512} << 20;  // 512 MiB of text
  int max_frames = 2'000'000;
  int max_joints = 1024;                           // joints plus end sites
};

// Parses BVH text. `source_name` names the input in errors, which have the form
// "<source_name>:<line>: expected <what>, got <what>" (status INVALID_ARGUMENT, or
// OUT_OF_RANGE for a limit). Accepts LF or CRLF, tabs and any whitespace, exponent
// notation, any hierarchy depth and any channels per joint. Rejects unbalanced braces,
// unknown channel names, duplicate joint names, a missing MOTION section, Frame Time <= 0,
// motion lines with the wrong number of values, non-numeric, NaN or infinite values, and a
// Frames: count larger than the motion lines present (a truncated file). More whole motion
// lines than Frames: announces (an exporter's off-by-one) are read as the announced count,
// with a warning in Bvh::warnings.
//
// The details of "strict but fair": one ROOT per file; a joint is "ROOT|JOINT <name>" (the
// name is the rest of the line, so it may contain spaces, and the '{' may end that line),
// then OFFSET with 3 numbers and CHANNELS with a count from 0 to 6 and that many distinct
// names, each on one line; at most one End Site per joint; at least one channel in the file.
// Each frame is one line; blank lines may follow the last frame only. A UTF-8 byte order
// mark and a leading '+' on numbers are accepted. Whole-input errors (max_bytes, empty
// input) name line 1.
absl::StatusOr<Bvh> ParseBvh(std::string_view text, std::string_view source_name = "<memory>",
                             const BvhLimits& limits = {});

// Reads and parses a file; errors name the path. A file over limits.max_bytes is refused
// before it is read; a file that cannot be read gives the errno's status (NOT_FOUND, ...).
absl::StatusOr<Bvh> ReadBvhFile(const std::string& path, const BvhLimits& limits = {});

// BVH text of `bvh` (tabs, LF, enough digits that ParseBvh gives the values back within 1e-6
// relative). `bvh` must be well formed (as ParseBvh returns it).
std::string FormatBvh(const Bvh& bvh);

// Writes FormatBvh(bvh) to `path` durably (durable_file.h: through "<path>.tmp-<pid>", synced, renamed over
// `path`, so readers never see half a file); errors name the path.
absl::Status WriteBvhFile(const Bvh& bvh, const std::string& path);

}  // namespace motionstyle
