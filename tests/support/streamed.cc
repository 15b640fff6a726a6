#include "streamed.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "motionstyle/stylizer.h"

namespace motionstyle::testing {

Streamed StreamClip(StreamStylizer& stream, const Clip& source, int chunk) {
  std::vector<StreamFrame> frames;
  Streamed out;
  for (int f = 0; f < source.num_frames; f += chunk) {
    const std::size_t before = frames.size();
    const absl::Status pushed = stream.Push(SubClip(source, f, std::min(source.num_frames, f + chunk)), &frames);
    EXPECT_TRUE(pushed.ok()) << pushed;
    const int arrived = std::min(source.num_frames, f + chunk) - 1;
    for (std::size_t i = before; i < frames.size(); ++i)
      out.worst_wait = std::max(out.worst_wait,
                                arrived - static_cast<int>(std::floor(frames[i].source_time * source.frame_rate + 1e-6)));
  }
  stream.Finish(&frames);
  out.clip = RestClip(source.skeleton, static_cast<int>(frames.size()), source.frame_rate);
  for (std::size_t f = 0; f < frames.size(); ++f) {
    for (int j = 0; j < source.num_joints(); ++j) {
      out.clip.rotation(static_cast<int>(f), j) = frames[f].rotations[j];
      out.clip.translation(static_cast<int>(f), j) = frames[f].translations[j];
    }
    out.source_time.push_back(frames[f].source_time);
  }
  return out;
}

// Largest differences between two results of one source: root position (cm), joint rotation
// (radians, over every joint and frame) and source time (seconds).
namespace {

struct Difference {
  double root = 0, rotation = 0, source_time = 0;
};
Difference Compare(const Clip& a, const std::vector<double>& a_time, const Clip& b, const std::vector<double>& b_time,
                   int root_joint) {
  Difference d;
  for (int f = 0; f < std::min(a.num_frames, b.num_frames); ++f) {
    d.root = std::max(d.root, (a.translation(f, root_joint) - b.translation(f, root_joint)).norm());
    for (int j = 0; j < a.num_joints(); ++j)
      d.rotation = std::max(d.rotation, a.rotation(f, j).angularDistance(b.rotation(f, j)));
    d.source_time = std::max(d.source_time, std::abs(a_time[f] - b_time[f]));
  }
  return d;
}

}  // namespace

// The stream's own causal choices off (content term, smoothing, foot clean-up): what is left
// is the one core, so a stream given the clip's statistics from its first frame is the
// offline result up to float rounding (the offline encoder's product groups rows
// differently), for 1- and 8-frame messages.
void ExpectStreamIsOffline(const Model& model, const Clip& source, const std::vector<WeightedStyle>& styles) {
  const SourceStatistics known = *SourceStatisticsOf(model, source);
  StylizeOptions offline_options;
  offline_options.keep_content = false;
  offline_options.smoothing_frames = 0;
  offline_options.clean_up_feet = false;
  const StylizedClip offline = *Stylize(model, source, styles, offline_options);
  for (int chunk : {1, 8}) {
    StreamOptions options;
    options.keep_content = false;
    options.smoothing_frames = 0;
    options.clean_up_feet = false;
    options.known_source = &known;
    options.max_warp_seconds = kMaxWarpSeconds;  // no cap within this clip
    auto stream = *StreamStylizer::Create(model, styles, Curve::Constant(1), options);
    const Streamed streamed = StreamClip(*stream, source, chunk);
    EXPECT_LE(streamed.worst_wait, stream->Lookahead() + chunk - 1);
    ASSERT_EQ(streamed.clip.num_frames, offline.clip.num_frames);
    const Difference d =
        Compare(streamed.clip, streamed.source_time, offline.clip, offline.source_time, model.layout.trajectory_joint);
    std::printf("%d-frame messages, %d frames: largest difference to offline: root %.2g cm, rotation %.2g rad, "
                "source time %.2g s\n", chunk, streamed.clip.num_frames, d.root, d.rotation, d.source_time);
    EXPECT_LE(d.root, 1e-3);
    EXPECT_LE(d.rotation, 1e-4);
    EXPECT_LE(d.source_time, 1e-9);
  }
}

}  // namespace motionstyle::testing
