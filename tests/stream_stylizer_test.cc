// The converter's core as a stream: knowing its source's statistics it gives what the offline
// converter (the same core over the whole clip) gives, to float precision, whatever the
// message size; its lookahead is what it claims; controls change strength and style
// mid-stream without jumps; memory stays bounded.
#include "motionstyle/stream_stylizer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "motionstyle/gait.h"
#include "motionstyle/metrics.h"
#include "motionstyle/motion_codec.h"
#include "motionstyle/synthetic_motion.h"
#include "streamed.h"
#include "synthetic_model.h"
#include "test_data.h"

namespace motionstyle {
namespace {

using testing::StreamClip;
using testing::Streamed;

using testing::ExpectStreamIsOffline;

TEST(StreamStylizerRealData, KnownStatisticsGiveTheOfflineResultToFloatPrecision) {
  MOTIONSTYLE_REQUIRE_REAL_DATA();
  const Model model = *LoadModel(DefaultModelPath());
  const std::string dir = testing::DataDir() + "/bandai/dataset-2/";
  const StyleBank style = *BuildStyleBank(model, testing::ReadTestClip(dir + "dataset-2_walk_active_001.bvh"));
  ExpectStreamIsOffline(model, testing::ReadTestClip(dir + "dataset-2_walk_normal_001.bvh"), {{&style}});
}

TEST(StreamStylizerRealData, StreamedIsCloseToOffline) {
  MOTIONSTYLE_REQUIRE_REAL_DATA();
  const Model model = *LoadModel(DefaultModelPath());
  const std::string dir = testing::DataDir() + "/bandai/dataset-2/";
  const Clip source = testing::ReadTestClip(dir + "dataset-2_walk_normal_001.bvh");
  const StyleBank style = *BuildStyleBank(model, testing::ReadTestClip(dir + "dataset-2_walk_active_001.bvh"));
  const SourceStatistics known = *SourceStatisticsOf(model, source);
  for (bool content : {false, true})
    for (bool feet : {false, true}) {
      StylizeOptions offline_options;
      offline_options.clean_up_feet = feet;
      offline_options.keep_content = content;
      const StylizedClip offline = *Stylize(model, source, {{&style, Curve::Constant(1)}}, offline_options);
      for (int chunk : {1, 8}) {
        StreamOptions options;
        options.keep_content = content;
        options.clean_up_feet = feet;
        options.known_source = &known;
        options.max_warp_seconds = kMaxWarpSeconds;  // no cap within this clip
        auto stream = *StreamStylizer::Create(model, {&style}, {1.0}, options);
        const Streamed streamed = StreamClip(*stream, source, chunk);
        const double error = MeanJointPositionError(model.layout, offline.clip, streamed.clip);
        std::printf("content term %s, foot clean-up %s, %d-frame messages: %d frames streamed, %d offline; mean "
                    "joint distance to the offline result %.3f cm; worst wait %d frames (lookahead %d)\n",
                    content ? "on" : "off", feet ? "on" : "off", chunk, streamed.clip.num_frames,
                    offline.clip.num_frames, error, streamed.worst_wait, stream->Lookahead());
        EXPECT_EQ(streamed.clip.num_frames, offline.clip.num_frames);
        // One core, the same statistics: what differs is the stream's shorter smoothing reach
        // and, with the content term, its trailing rather than centred average; with the foot
        // clean-up, its floor read within the stream's lookahead (its anchors are offline's).
        EXPECT_LE(error, content ? 3.0 : feet ? 1.0 : 0.5);
        // Frames arrive `chunk` at a time, so an output frame can wait for the rest of its message.
        EXPECT_LE(streamed.worst_wait, stream->Lookahead() + chunk - 1);
      }
    }
}

// Real pairs in low-latency mode against the default stream: what the smaller lookahead costs;
// and what the foot clean-up does to each. (bench/style_quality has issue 10's whole table.)
TEST(StreamStylizerRealData, LowLatencyQualityCost) {
  MOTIONSTYLE_REQUIRE_REAL_DATA();
  const Model model = *LoadModel(DefaultModelPath());
  const std::string dir = testing::DataDir() + "/bandai/dataset-2/";
  struct Sum { double cadence_gap = 0, skating = 0, jerk = 0; } normal, low, real, normal_raw, low_raw;
  double source_gap = 0;
  const std::vector<std::pair<std::string, std::string>> pairs = {
      {"walk_normal_001", "walk_active_001"}, {"walk_masculine_001", "walk_active_002"},
      {"walk_active_003", "walk_masculine_002"}, {"walk_feminine_001", "walk_elderly_001"},
      {"walk_youthful_001", "walk_masculine_003"}, {"walk_exhausted_001", "walk_active_004"}};
  for (const auto& [source_name, style_name] : pairs) {
    const Clip source = testing::ReadTestClip(dir + "dataset-2_" + source_name + ".bvh");
    const Clip style_clip = testing::ReadTestClip(dir + "dataset-2_" + style_name + ".bvh");
    const double cs = Cadence(model.layout, source), ct = Cadence(model.layout, style_clip);
    source_gap += std::abs(cs - ct);
    real.skating += FootSkating(model.layout, source);
    real.jerk += MeanJointJerk(model.layout, source);
    for (bool low_latency : {false, true})
      for (bool feet : {true, false}) {
        const StyleBank bank = *BuildStyleBank(model, style_clip, low_latency ? 8 : 0);
        StreamOptions options;
        options.low_latency = low_latency;
        options.clean_up_feet = feet;
        auto stream = *StreamStylizer::Create(model, {&bank}, {1.0}, options);
        const Streamed out = StreamClip(*stream, source, 1);
        Sum& sum = low_latency ? (feet ? low : low_raw) : (feet ? normal : normal_raw);
        sum.cadence_gap += std::abs(Cadence(model.layout, out.clip) - ct);
        sum.skating += FootSkating(model.layout, out.clip);
        sum.jerk += MeanJointJerk(model.layout, out.clip);
      }
  }
  const double n = static_cast<double>(pairs.size());
  std::printf("%zu real pairs streamed frame by frame (lookahead %d vs %d frames):\n", pairs.size(),
              StreamStylizer::Lookahead(model, StreamOptions()), [&] {
                StreamOptions o;
                o.low_latency = true;
                return StreamStylizer::Lookahead(model, o);
              }());
  std::printf("  cadence gap left: default %.2f, low latency %.2f\n", normal.cadence_gap / source_gap,
              low.cadence_gap / source_gap);
  std::printf("  skating: real %.1f, default %.1f, low latency %.1f cm/s; without the foot clean-up %.1f and %.1f\n",
              real.skating / n, normal.skating / n, low.skating / n, normal_raw.skating / n, low_raw.skating / n);
  std::printf("  jerk: real %.0f, default %.0f, low latency %.0f cm/s^3; without the foot clean-up %.0f and %.0f\n",
              real.jerk / n, normal.jerk / n, low.jerk / n, normal_raw.jerk / n, low_raw.jerk / n);
  EXPECT_LT(normal.cadence_gap / source_gap, 0.5);
  // The clean-up takes a fifth of the sliding off at least (offline's takes a third), and the
  // result is no jerkier than issue 10's bar (1.5x real).
  EXPECT_LE(normal.skating, 0.8 * normal_raw.skating);
  EXPECT_LE(low.skating, 0.8 * low_raw.skating);
  EXPECT_LE(normal.jerk, 1.5 * real.jerk);
}

// Synthetic walks on the project's own small model: these run everywhere.
struct SyntheticStream : ::testing::Test {
  const Model& model = testing::SyntheticModel();
  Clip Walk(double cadence, int frames = 300, double turn = 0) {
    SyntheticWalk w;
    w.frames = frames;
    w.cadence = cadence;
    w.turn_rate = turn;
    return MakeSyntheticWalk(w);
  }
};

TEST_F(SyntheticStream, LookaheadsMeetTheirBoundsAndAreHonoured) {
  StreamOptions low;
  low.low_latency = true;
  const Model real = *LoadModel(DefaultModelPath());  // the bundled model's kernel and rate
  EXPECT_LE(StreamStylizer::Lookahead(real, StreamOptions()), 56);
  EXPECT_LE(StreamStylizer::Lookahead(real, low), 24);
  // The foot clean-up's share (6 output frames each).
  StreamOptions no_feet, low_no_feet = low;
  no_feet.clean_up_feet = low_no_feet.clean_up_feet = false;
  EXPECT_LE(StreamStylizer::Lookahead(real, no_feet), 49);
  EXPECT_LE(StreamStylizer::Lookahead(real, low_no_feet), 16);
  // A cached 16-frame bank serves low-latency streams too (they re-cut it to 8 frames).
  const StyleBank bank = *BuildStyleBank(model, Walk(2.2));
  for (bool low_latency : {false, true})
    for (bool feet : {true, false}) {
      StreamOptions options;
      options.low_latency = low_latency;
      options.clean_up_feet = feet;
      auto stream = *StreamStylizer::Create(model, {&bank}, {1.0}, options);
      const Streamed out = StreamClip(*stream, Walk(1.6), 1);
      std::printf("low latency %d, foot clean-up %d: worst wait %d frames, lookahead %d\n", low_latency, feet,
                  out.worst_wait, stream->Lookahead());
      EXPECT_LE(out.worst_wait, stream->Lookahead());
      EXPECT_GT(out.clip.num_frames, 200);
    }
}

TEST_F(SyntheticStream, KnownStatisticsGiveTheOfflineResultToFloatPrecision) {
  const StyleBank style = *BuildStyleBank(model, Walk(2.2));
  ExpectStreamIsOffline(model, Walk(1.6, 300, 0.4), {{&style}});
}

TEST_F(SyntheticStream, MessageSizeDoesNotChangeTheResult) {
  const StyleBank bank = *BuildStyleBank(model, Walk(2.2));
  const Clip source = Walk(1.6);
  auto a = *StreamStylizer::Create(model, {&bank}, {1.0}, StreamOptions());
  auto b = *StreamStylizer::Create(model, {&bank}, {1.0}, StreamOptions());
  const Streamed one = StreamClip(*a, source, 1), many = StreamClip(*b, source, 37);
  ASSERT_EQ(one.clip.num_frames, many.clip.num_frames);
  EXPECT_LE(MeanJointPositionError(model.layout, one.clip, many.clip), 1e-3);
}

// A rigid stream keeps the source's timing: one output frame per source frame, the last
// included, each showing its own source frame, whatever the length and message size.
TEST_F(SyntheticStream, RigidStreamsGiveEverySourceFrame) {
  const StyleBank bank = *BuildStyleBank(model, Walk(2.2));
  StreamOptions rigid;
  rigid.elastic = false;
  for (int frames : {273, 288, 301})
    for (int chunk : {1, 8}) {
      const Clip source = Walk(1.6, frames);
      auto stream = *StreamStylizer::Create(model, {&bank}, {1.0}, rigid);
      const Streamed out = StreamClip(*stream, source, chunk);
      ASSERT_EQ(out.clip.num_frames, frames) << chunk << "-frame messages";
      double worst = 0;
      for (int f = 0; f < frames; ++f) worst = std::max(worst, std::abs(out.source_time[f] * source.frame_rate - f));
      EXPECT_LT(worst, 1e-6) << frames << " frames, " << chunk << "-frame messages";
    }
}

// Largest frame-to-frame move of any joint over a sequence of poses, leaving out the last
// frames, where the clip's end (zero padding after the last latent, as offline) dominates.
double LargestMove(const Skeleton& skeleton, std::vector<StreamFrame> frames) {
  frames.resize(frames.size() > 8 ? frames.size() - 8 : 0);
  const int J = skeleton.num_joints();
  std::vector<Quat> wr(J);
  std::vector<Vec3> previous(J), current(J);
  double m = 0;
  for (std::size_t f = 0; f < frames.size(); ++f) {
    ForwardKinematics(skeleton, frames[f].rotations.data(), frames[f].translations.data(), wr.data(), current.data());
    if (f > 0)
      for (int j = 0; j < J; ++j) m = std::max(m, (current[j] - previous[j]).norm());
    std::swap(previous, current);
  }
  return m;
}

TEST_F(SyntheticStream, StrengthAndStyleChangeMidStreamWithoutJumps) {
  const StyleBank fast = *BuildStyleBank(model, Walk(2.2)), slow = *BuildStyleBank(model, Walk(1.3));
  const Clip source = Walk(1.7, 450);
  auto run = [&](const StyleBank& first, bool controls) {
    auto stream = *StreamStylizer::Create(model, {&first}, {1.0}, StreamOptions());
    std::vector<StreamFrame> frames;
    for (int f = 0; f < source.num_frames; ++f) {
      if (controls && f == 100) {
        EXPECT_TRUE(stream->SetStrength(0.3, 1.0).ok());
      }
      if (controls && f == 200) {
        EXPECT_EQ(stream->AddStyle(&slow), 1);
        EXPECT_TRUE(stream->SetWeights({0, 1}, 1.5).ok());
      }
      EXPECT_TRUE(stream->Push(SubClip(source, f, f + 1), &frames).ok());
    }
    stream->Finish(&frames);
    return frames;
  };
  const std::vector<StreamFrame> controlled = run(fast, true);
  ASSERT_GT(controlled.size(), 300u);
  // The bound: the larger of the source's own largest move and each style's on its own (a
  // faster style moves further per frame); the changes themselves must add no jump.
  std::vector<StreamFrame> source_frames(source.num_frames);
  for (int f = 0; f < source.num_frames; ++f)
    for (int j = 0; j < source.num_joints(); ++j) {
      source_frames[f].rotations.push_back(source.rotation(f, j));
      source_frames[f].translations.push_back(source.translation(f, j));
    }
  const double bound = std::max({LargestMove(source.skeleton, source_frames), LargestMove(source.skeleton, run(fast, false)),
                                 LargestMove(source.skeleton, run(slow, false))});
  const double moved = LargestMove(source.skeleton, controlled);
  std::printf("largest joint move per frame: with strength and style changes %.2f cm, without (source, each style) %.2f\n",
              moved, bound);
  EXPECT_LE(moved, 1.05 * bound);
  for (std::size_t f = 1; f < controlled.size(); ++f) EXPECT_GE(controlled[f].source_time, controlled[f - 1].source_time - 1e-9);
}

TEST_F(SyntheticStream, EndlessStreamKeepsMemoryAndWarpBounded) {
  const StyleBank slow = *BuildStyleBank(model, Walk(1.2));
  const Clip source = Walk(2.2, 600);
  StreamOptions options;
  options.max_warp_seconds = 1.0;
  auto stream = *StreamStylizer::Create(model, {&slow}, {1.0}, options);
  std::vector<StreamFrame> frames;
  std::size_t memory_early = 0;
  long worst_warp = 0;
  for (int loop = 0; loop < 20; ++loop)
    for (int f = 0; f < source.num_frames; f += 10) {
      ASSERT_TRUE(stream->Push(SubClip(source, f, f + 10), &frames).ok());
      worst_warp = std::max(worst_warp, std::abs(stream->frames_out() - stream->frames_in()));
      if (loop == 2 && f == 0) memory_early = stream->MemoryBytes();
    }
  const std::size_t memory_late = stream->MemoryBytes();
  std::printf("12,000 frames: memory %zu bytes after 1,200, %zu at the end; largest |out - in| %ld frames\n",
              memory_early, memory_late, worst_warp);
  EXPECT_LE(memory_late, memory_early * 1.2 + 4096);
  EXPECT_LE(worst_warp, 30 + 2 * 16 + stream->Lookahead());
}

// A low-latency stream re-cuts its banks; a re-cut copy shares its original's search
// product, so the stream counts it only when the copy had to lay out its own.
TEST_F(SyntheticStream, ALowLatencyStreamCountsOnlyTheSearchProductItOwns) {
  const StyleBank shared = *BuildStyleBank(model, Walk(1.2));
  StyleBank alone = shared;
  alone.search_weights = nullptr;  // as a bank put together by hand
  StreamOptions options;
  options.low_latency = true;
  auto sharing = *StreamStylizer::Create(model, {&shared}, {1.0}, options);
  auto owning = *StreamStylizer::Create(model, {&alone}, {1.0}, options);
  ASSERT_TRUE(shared.has_search_weights());
  EXPECT_EQ(owning->MemoryBytes() - sharing->MemoryBytes(), shared.SearchWeightsBytes());
  EXPECT_GT(shared.SearchWeightsBytes(), 0u);
}

TEST_F(SyntheticStream, BadFramesAreRefusedAndTheStreamContinues) {
  const StyleBank bank = *BuildStyleBank(model, Walk(2.0));
  auto stream = *StreamStylizer::Create(model, {&bank}, {1.0}, StreamOptions());
  std::vector<StreamFrame> frames;
  Clip bad = Walk(1.6, 5);
  bad.rotation(2, 3).w() = NAN;
  EXPECT_EQ(stream->Push(bad, &frames).code(), absl::StatusCode::kInvalidArgument);
  Clip renamed = Walk(1.6, 5);
  renamed.skeleton.names[4] = "Kopf";
  const absl::Status status = stream->Push(renamed, &frames);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(status.message()).find("Kopf"), std::string::npos) << status;
  EXPECT_TRUE(stream->Push(Walk(1.6, 100), &frames).ok());
  EXPECT_EQ(stream->SetStrength(1.5, 0).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(stream->SetWeights({1, 2}, 0).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(StreamStylizer::Create(model, {&bank}, {0.0}, StreamOptions()).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace motionstyle
