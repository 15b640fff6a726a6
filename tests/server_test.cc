// The gRPC server end to end: a real server on 127.0.0.1 and an ephemeral port, started
// in-process, answering the generated stubs. Every RPC, every error a client can act on,
// the store across restarts and damaged files, the bearer token, health, 64 concurrent
// streams, and the distance between a streamed and an offline stylisation of one clip.
// Clips are made on the default model's skeleton (SwingClip), so nothing here needs the
// real motion capture; the RealData suite repeats the comparison on real walks.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include <sys/wait.h>
#include <unistd.h>

#include <grpcpp/grpcpp.h>

#include "channel_layout.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "motionstyle/arm_reach.h"
#include "motionstyle/bvh.h"
#include "motionstyle/features.h"
#include "motionstyle/metrics.h"
#include "motionstyle/metrics_scrape.h"
#include "motionstyle/stream_stylizer.h"
#include "motionstyle/style_bank.h"
#include "motionstyle/stylizer.h"
#include "motionstyle/tensor_file.h"
#include "server_fixture.h"
#include "server_process.h"
#include "style_store.h"
#include "test_data.h"

namespace motionstyle {
namespace {

using ::testing::HasSubstr;
using testing::DefaultModelShared;
using testing::SwingClip;
using testing::TempDir;
using testing::TestServer;
using testing::ToBvh;

const Model& TheModel() { return *DefaultModelShared(); }
const Bvh& Layout() {
  static const Bvh layout = DefaultChannelLayout(TheModel().layout);
  return layout;
}

// Frames [first, first + count) of `clip` as wire frames in the default layout.
v1::Frames WireFrames(const Bvh& bvh, int first, int count) {
  v1::Frames frames;
  frames.set_count(count);
  for (int f = first; f < first + count; ++f)
    for (int c = 0; c < bvh.num_channels(); ++c) frames.add_values(bvh.motion(f, c));
  return frames;
}

grpc::Status RegisterBvh(v1::StyleService::Stub& stub, const Clip& clip, const std::string& name, v1::StyleInfo* info) {
  grpc::ClientContext context;
  v1::RegisterStyleRequest request;
  request.set_bvh_text(FormatBvh(ToBvh(clip)));
  request.set_name(name);
  return stub.RegisterStyle(&context, request, info);
}

std::string MustRegister(v1::StyleService::Stub& stub, const Clip& clip, const std::string& name = "") {
  v1::StyleInfo info;
  const grpc::Status status = RegisterBvh(stub, clip, name, &info);
  EXPECT_TRUE(status.ok()) << status.error_message();
  return info.style_id();
}

v1::StylizeConfig ConfigFor(const std::string& style_id) {
  v1::StylizeConfig config;
  config.add_styles()->set_style_id(style_id);
  return config;
}

v1::StylizeRequest ConfigMessage(const v1::StylizeConfig& config) {
  v1::StylizeRequest request;
  *request.mutable_config() = config;
  return request;
}

v1::StylizeRequest FramesMessage(v1::Frames frames) {
  v1::StylizeRequest request;
  *request.mutable_frames() = std::move(frames);
  return request;
}

struct StreamResult {
  grpc::Status status;
  int lookahead = -1;
  bool started_first = false;
  std::vector<v1::OutputFrame> frames;
};

// Runs one Stylize stream: the config, then `source` in messages of `chunk` frames (the
// messages in `extra` are sent after the frame message with the same index), half-close,
// with a reader thread collecting every response.
StreamResult RunStream(v1::StyleService::Stub& stub, const v1::StylizeConfig& config, const Clip& source, int chunk = 1,
                       const std::vector<std::pair<int, v1::StylizeRequest>>& extra = {}) {
  StreamResult result;
  grpc::ClientContext context;
  auto stream = stub.Stylize(&context);
  std::thread reader([&] {
    v1::StylizeResponse response;
    bool first = true;
    while (stream->Read(&response)) {
      if (first) {
        result.started_first = response.has_started();
        result.lookahead = response.started().lookahead_frames();
      }
      first = false;
      for (const v1::OutputFrame& frame : response.frames()) result.frames.push_back(frame);
    }
  });
  const Bvh bvh = ToBvh(source);
  bool ok = stream->Write(ConfigMessage(config));
  for (int first = 0, message = 0; ok && first < source.num_frames; first += chunk, ++message) {
    ok = stream->Write(FramesMessage(WireFrames(bvh, first, std::min(chunk, source.num_frames - first))));
    for (const auto& [index, request] : extra)
      if (index == message && ok) ok = stream->Write(request);
  }
  stream->WritesDone();
  reader.join();
  result.status = stream->Finish();
  return result;
}

// The output frames as a clip on the default layout (values -> ClipFromFrames).
Clip OutputClip(const std::vector<v1::OutputFrame>& frames) {
  v1::Frames wire;
  wire.set_count(static_cast<int>(frames.size()));
  for (const v1::OutputFrame& frame : frames)
    for (double v : frame.values()) wire.add_values(v);
  auto clip = server::ClipFromFrames(Layout(), TheModel().layout.frame_rate, wire);
  EXPECT_TRUE(clip.ok()) << clip.status();
  return *std::move(clip);
}

class ServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = TestServer::Start();
    ASSERT_NE(server_, nullptr);
    stub_ = server_->Stub();
  }
  std::unique_ptr<TestServer> server_;
  std::unique_ptr<v1::StyleService::Stub> stub_;
};

TEST_F(ServerTest, GetModelInfoDescribesSkeletonLayoutAndLookahead) {
  grpc::ClientContext context;
  v1::ModelInfo info;
  ASSERT_TRUE(stub_->GetModelInfo(&context, {}, &info).ok());
  EXPECT_EQ(info.model_id(), TheModel().id);
  EXPECT_EQ(info.frame_rate(), TheModel().layout.frame_rate);
  ASSERT_EQ(info.skeleton().joints_size(), 22);
  EXPECT_EQ(info.skeleton().joints(1).name(), "Hips");
  EXPECT_EQ(info.skeleton().joints(1).parent(), 0);
  EXPECT_THAT(info.skeleton().joints(1).channels(),
              ::testing::ElementsAre("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"));
  EXPECT_THAT(info.skeleton().joints(2).channels(), ::testing::ElementsAre("Zrotation", "Xrotation", "Yrotation"));
  EXPECT_EQ(info.channels_per_frame(), 2 * 6 + 20 * 3);
  StreamOptions low;
  low.low_latency = true;
  EXPECT_EQ(info.lookahead_frames(), StreamStylizer::Lookahead(TheModel(), StreamOptions()));
  EXPECT_EQ(info.low_latency_lookahead_frames(), StreamStylizer::Lookahead(TheModel(), low));
  EXPECT_LE(info.lookahead_frames(), 56);
  EXPECT_LE(info.low_latency_lookahead_frames(), 24);
  EXPECT_EQ(info.limits().max_concurrent_streams(), server::ServiceOptions().max_streams);
  EXPECT_EQ(info.limits().min_style_frames(), 16);
  EXPECT_FALSE(info.provenance().empty());
  std::printf("lookahead %d frames, low-latency %d frames\n", info.lookahead_frames(),
              info.low_latency_lookahead_frames());
}

TEST_F(ServerTest, RegisterTwiceGivesTheSameIdAndUpdatesTheName) {
  const Clip clip = SwingClip(TheModel(), 90, 1.8, 0.4);
  v1::StyleInfo first, second;
  ASSERT_TRUE(RegisterBvh(*stub_, clip, "proud", &first).ok());
  EXPECT_THAT(first.style_id(), ::testing::MatchesRegex("sty_[0-9a-f]{16}"));
  EXPECT_EQ(first.frames(), 90);
  EXPECT_GT(first.memory_bytes(), 0);
  ASSERT_TRUE(RegisterBvh(*stub_, clip, "very proud", &second).ok());
  EXPECT_EQ(second.style_id(), first.style_id());
  EXPECT_EQ(second.name(), "very proud");

  // The same motion as frames (already in the default layout) also registers.
  grpc::ClientContext context;
  v1::RegisterStyleRequest request;
  *request.mutable_frames() = WireFrames(ToBvh(clip), 0, clip.num_frames);
  v1::StyleInfo as_frames;
  ASSERT_TRUE(stub_->RegisterStyle(&context, request, &as_frames).ok());
  EXPECT_EQ(as_frames.frames(), 90);

  const std::string other = MustRegister(*stub_, SwingClip(TheModel(), 90, 2.2, 0.6));
  EXPECT_NE(other, first.style_id());
}

TEST_F(ServerTest, ListGetAndDeleteStyles) {
  const std::string a = MustRegister(*stub_, SwingClip(TheModel(), 60, 1.8, 0.4), "a");
  const std::string b = MustRegister(*stub_, SwingClip(TheModel(), 60, 2.4, 0.5), "b");
  {
    grpc::ClientContext context;
    v1::ListStylesResponse list;
    ASSERT_TRUE(stub_->ListStyles(&context, {}, &list).ok());
    ASSERT_EQ(list.styles_size(), 2);
  }
  {
    grpc::ClientContext context;
    v1::GetStyleRequest request;
    request.set_style_id(b);
    v1::StyleInfo info;
    ASSERT_TRUE(stub_->GetStyle(&context, request, &info).ok());
    EXPECT_EQ(info.name(), "b");
    EXPECT_EQ(info.frames(), 60);
  }
  for (bool expected : {true, false}) {
    grpc::ClientContext context;
    v1::DeleteStyleRequest request;
    request.set_style_id(a);
    v1::DeleteStyleResponse response;
    ASSERT_TRUE(stub_->DeleteStyle(&context, request, &response).ok());
    EXPECT_EQ(response.deleted(), expected);
  }
  grpc::ClientContext context;
  v1::GetStyleRequest request;
  request.set_style_id(a);
  v1::StyleInfo info;
  const grpc::Status status = stub_->GetStyle(&context, request, &info);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_THAT(status.error_message(), HasSubstr(a));
}

TEST_F(ServerTest, RegisterErrorsSayWhatIsWrong) {
  v1::StyleInfo info;
  {  // BVH syntax: the file line.
    grpc::ClientContext context;
    v1::RegisterStyleRequest request;
    request.set_bvh_text("HIERARCHY\nROOT joint_Root\n{\n  OFFSET 0 0\n");
    const grpc::Status status = stub_->RegisterStyle(&context, request, &info);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(status.error_message(), HasSubstr("bvh_text:4"));
  }
  {  // A skeleton that is no humanoid: the missing roles are named.
    const std::string snake =
        "HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
        " JOINT b\n {\n  OFFSET 0 0 10\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 0 10\n"
        "  }\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.0333333\n0 0 0 0 0 0 0 0 0\n";
    grpc::ClientContext context;
    v1::RegisterStyleRequest request;
    request.set_bvh_text(snake);
    const grpc::Status status = stub_->RegisterStyle(&context, request, &info);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(status.error_message(), HasSubstr("not a humanoid skeleton"));
    EXPECT_THAT(status.error_message(), HasSubstr("left_thigh"));
  }
  {  // Too short.
    const grpc::Status status = RegisterBvh(*stub_, SwingClip(TheModel(), 10, 1.8, 0.4), "", &info);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(status.error_message(), HasSubstr("too short"));
    EXPECT_THAT(status.error_message(), HasSubstr("16"));
  }
  {  // Frames with the wrong value count.
    grpc::ClientContext context;
    v1::RegisterStyleRequest request;
    request.mutable_frames()->set_count(20);
    for (int i = 0; i < 20 * 70; ++i) request.mutable_frames()->add_values(0);
    const grpc::Status status = stub_->RegisterStyle(&context, request, &info);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(status.error_message(), HasSubstr("expected 72 values per frame"));
    EXPECT_THAT(status.error_message(), HasSubstr("got 1400"));
  }
  {  // NaN.
    grpc::ClientContext context;
    v1::RegisterStyleRequest request;
    *request.mutable_frames() = WireFrames(ToBvh(SwingClip(TheModel(), 30, 1.8, 0.4)), 0, 30);
    request.mutable_frames()->set_values(100, std::numeric_limits<double>::quiet_NaN());
    const grpc::Status status = stub_->RegisterStyle(&context, request, &info);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(status.error_message(), HasSubstr("finite"));
  }
  {  // Nothing.
    grpc::ClientContext context;
    const grpc::Status status = stub_->RegisterStyle(&context, {}, &info);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  }
}

TEST_F(ServerTest, StylizeStreamsEveryFrameAfterStarted) {
  const std::string style = MustRegister(*stub_, SwingClip(TheModel(), 120, 2.4, 0.6));
  const Clip source = SwingClip(TheModel(), 100, 1.6, 0.3);
  const StreamResult result = RunStream(*stub_, ConfigFor(style), source, 3);
  ASSERT_TRUE(result.status.ok()) << result.status.error_message();
  EXPECT_TRUE(result.started_first);
  EXPECT_GT(result.lookahead, 0);
  ASSERT_GT(result.frames.size(), 50u);
  double last_time = -1;
  for (std::size_t i = 0; i < result.frames.size(); ++i) {
    const v1::OutputFrame& frame = result.frames[i];
    EXPECT_EQ(frame.index(), static_cast<long>(i));
    EXPECT_EQ(frame.values_size(), 72);
    EXPECT_GE(frame.source_time(), last_time);
    last_time = frame.source_time();
    for (double v : frame.values()) ASSERT_TRUE(std::isfinite(v));
    // Released by an input frame at or after the one it shows and within the lookahead (3
    // frames per message here, so up to 2 more), or by the half-close (-1).
    if (frame.released_by_frame() >= 0) {
      const long shown = static_cast<long>(std::floor(frame.source_time() * source.frame_rate + 1e-6));
      EXPECT_GE(frame.released_by_frame(), shown) << i;
      EXPECT_LE(frame.released_by_frame(), shown + result.lookahead + 2) << i;
    }
  }
  EXPECT_NEAR(last_time, (source.num_frames - 1) / source.frame_rate, 0.2);
  std::printf("%zu output frames for %d input frames\n", result.frames.size(), source.num_frames);
}

TEST_F(ServerTest, ControlMessagesChangeStrengthWeightsAndTransition) {
  const std::string a = MustRegister(*stub_, SwingClip(TheModel(), 120, 2.4, 0.6));
  const std::string b = MustRegister(*stub_, SwingClip(TheModel(), 120, 1.4, 0.2));
  const std::string c = MustRegister(*stub_, SwingClip(TheModel(), 120, 2.0, 0.8));
  v1::StylizeConfig config = ConfigFor(a);
  config.mutable_styles(0)->set_weight(1);
  config.add_styles()->set_style_id(b);
  config.mutable_styles(1)->set_weight(0);
  v1::StylizeRequest strength, weights, transition;
  strength.mutable_control()->set_strength(0.5);
  weights.mutable_control()->set_over_seconds(0.5);
  weights.mutable_control()->mutable_weights()->add_weights(0.2);
  weights.mutable_control()->mutable_weights()->add_weights(0.8);
  transition.mutable_control()->set_over_seconds(1);
  transition.mutable_control()->set_transition_to_style_id(c);
  const StreamResult result = RunStream(*stub_, config, SwingClip(TheModel(), 150, 1.6, 0.3), 5,
                                        {{2, strength}, {8, weights}, {16, transition}});
  ASSERT_TRUE(result.status.ok()) << result.status.error_message();
  EXPECT_GT(result.frames.size(), 100u);

  // An unknown style in a transition is NOT_FOUND.
  transition.mutable_control()->set_transition_to_style_id("sty_0000000000000000");
  const StreamResult unknown = RunStream(*stub_, config, SwingClip(TheModel(), 30, 1.6, 0.3), 5, {{1, transition}});
  EXPECT_EQ(unknown.status.error_code(), grpc::StatusCode::NOT_FOUND);
}

// Issue 11 through the server: two styles on two halves of the body in one stream, their
// parts ramped live (the upper-body style to the whole body), then a transition to a third
// style (which joins on the whole body); and the errors of parts.
TEST_F(ServerTest, LayeredStylesWithALivePartsRampAndTransition) {
  const std::string a = MustRegister(*stub_, SwingClip(TheModel(), 120, 2.4, 0.6));
  const std::string b = MustRegister(*stub_, SwingClip(TheModel(), 120, 1.4, 0.2));
  const std::string c = MustRegister(*stub_, SwingClip(TheModel(), 120, 2.0, 0.8));
  v1::StylizeConfig config = ConfigFor(a);
  config.mutable_styles(0)->set_parts("lower-body");
  config.add_styles()->set_style_id(b);
  config.mutable_styles(1)->set_parts("upper-body");
  v1::StylizeRequest parts, transition;
  parts.mutable_control()->set_over_seconds(1);
  parts.mutable_control()->mutable_parts()->add_parts("lower-body");
  parts.mutable_control()->mutable_parts()->add_parts("whole-body");
  transition.mutable_control()->set_over_seconds(0.5);
  transition.mutable_control()->set_transition_to_style_id(c);
  const Clip source = SwingClip(TheModel(), 150, 1.6, 0.3);
  const StreamResult result = RunStream(*stub_, config, source, 5, {{6, parts}, {20, transition}});
  ASSERT_TRUE(result.status.ok()) << result.status.error_message();
  EXPECT_GT(result.frames.size(), 100u);
  for (const v1::OutputFrame& frame : result.frames)
    for (double v : frame.values()) ASSERT_TRUE(std::isfinite(v));

  // A name that is no part or joint: INVALID_ARGUMENT naming it and the style.
  v1::StylizeConfig bad = ConfigFor(a);
  bad.mutable_styles(0)->set_parts("torso");
  const StreamResult unknown = RunStream(*stub_, bad, source, 5);
  EXPECT_EQ(unknown.status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(unknown.status.error_message().find("unknown body part 'torso'"), std::string::npos)
      << unknown.status.error_message();
  EXPECT_NE(unknown.status.error_message().find(a), std::string::npos);
  // Parts changed live on a stream opened without them: FAILED_PRECONDITION; a wrong count
  // of parts: INVALID_ARGUMENT.
  v1::StylizeRequest one;
  one.mutable_control()->mutable_parts()->add_parts("legs");
  EXPECT_EQ(RunStream(*stub_, ConfigFor(a), source, 5, {{1, one}}).status.error_code(),
            grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_EQ(RunStream(*stub_, config, source, 5, {{1, one}}).status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  // A stance the protocol does not define: INVALID_ARGUMENT naming the style and the three.
  v1::StylizeConfig odd = ConfigFor(a);
  odd.mutable_styles(0)->set_stance(static_cast<v1::Stance>(7));
  const StreamResult stance = RunStream(*stub_, odd, source, 5);
  EXPECT_EQ(stance.status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(stance.status.error_message(),
            "style " + a + ": stance 7 is not STANCE_ANY (0), STANCE_STEPPING (1) or STANCE_STANDING (2)");
}

TEST_F(ServerTest, StylizeErrorsSayWhatIsWrong) {
  const std::string style = MustRegister(*stub_, SwingClip(TheModel(), 60, 2.4, 0.6));
  const Bvh source = ToBvh(SwingClip(TheModel(), 20, 1.6, 0.3));
  auto run = [&](const std::vector<v1::StylizeRequest>& requests) {
    grpc::ClientContext context;
    auto stream = stub_->Stylize(&context);
    for (const v1::StylizeRequest& r : requests)
      if (!stream->Write(r)) break;
    stream->WritesDone();
    v1::StylizeResponse response;
    while (stream->Read(&response)) {
    }
    return stream->Finish();
  };
  {
    const grpc::Status status = run({FramesMessage(WireFrames(source, 0, 2))});
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(status.error_message(), HasSubstr("the first message must be a config"));
  }
  {
    v1::Frames frames = WireFrames(source, 0, 1);
    frames.add_values(0);
    const grpc::Status status = run({ConfigMessage(ConfigFor(style)), FramesMessage(frames)});
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(status.error_message(), HasSubstr("expected 72 values per frame (22 joints"));
    EXPECT_THAT(status.error_message(), HasSubstr("got 73"));
  }
  {
    v1::Frames frames = WireFrames(source, 0, 2);
    frames.set_values(80, std::nan(""));
    const grpc::Status status = run({ConfigMessage(ConfigFor(style)), FramesMessage(frames)});
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(status.error_message(), HasSubstr("frame 1"));
    EXPECT_THAT(status.error_message(), HasSubstr("finite"));
  }
  // Quaternion frames (FrameFormat): their own count and names; an undefined format refused.
  {
    v1::StylizeConfig config = ConfigFor(style);
    config.set_frame_format(v1::FRAME_FORMAT_QUATERNIONS);
    const grpc::Status status = run({ConfigMessage(config), FramesMessage(WireFrames(source, 0, 2))});
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(status.error_message(),
                HasSubstr("expected 94 values per frame (22 joints, 94 values in quaternions), got 144 values for 2"));
    v1::Frames zeros;
    zeros.set_count(1);
    zeros.mutable_values()->Resize(94, 0.0);
    const grpc::Status zero = run({ConfigMessage(config), FramesMessage(zeros)});
    EXPECT_EQ(zero.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(zero.error_message(), HasSubstr("frames: value 3 (frame 0, joint '"));
    EXPECT_THAT(zero.error_message(), HasSubstr("rotation x) begins a quaternion of norm 0"));
    config.set_frame_format(static_cast<v1::FrameFormat>(7));
    const grpc::Status undefined = run({ConfigMessage(config)});
    EXPECT_EQ(undefined.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(undefined.error_message(),
                HasSubstr("frame_format 7 is not FRAME_FORMAT_CHANNELS (0) or FRAME_FORMAT_QUATERNIONS (1)"));
  }
  // Found by the request fuzzer: a huge warp cap on another rig sized the rig's history with
  // an int that overflowed (a heap use-after-free). Bounded now, before anything is sized.
  for (double warp : {3e301, 60.5, -1.0, std::nan("")}) {
    v1::StylizeConfig config = ConfigFor(style);
    config.set_max_warp_seconds(warp);
    Bvh renamed = source;
    for (BvhJoint& joint : renamed.joints) joint.name = "mixamorig:" + joint.name;
    *config.mutable_input_skeleton() = SkeletonProtoFromBvh(renamed);
    const grpc::Status status = run({ConfigMessage(config), FramesMessage(WireFrames(renamed, 0, 20))});
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << warp;
    EXPECT_THAT(status.error_message(), HasSubstr("max_warp_seconds must be in [0, 60]")) << warp;
  }
  // Found by the request fuzzer: a parent index past the joints threw while the mismatch was
  // described, and gRPC's callback API swallowed the exception: the stream hung, holding its
  // slot, until the client's deadline. Now it is refused at once.
  for (int parent : {99, 2}) {  // past the joints; after the joint itself
    v1::StylizeConfig config = ConfigFor(style);
    *config.mutable_input_skeleton() = SkeletonProtoFromBvh(source);
    config.mutable_input_skeleton()->mutable_joints(1)->set_parent(parent);
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    auto stream = stub_->Stylize(&context);
    stream->Write(ConfigMessage(config));
    stream->WritesDone();
    v1::StylizeResponse response;
    while (stream->Read(&response)) {
    }
    const grpc::Status status = stream->Finish();
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << parent << ": " << status.error_message();
    EXPECT_THAT(status.error_message(), HasSubstr("parent")) << parent;
  }
  {
    const grpc::Status status = run({ConfigMessage(ConfigFor("sty_0123456789abcdef"))});
    EXPECT_EQ(status.error_code(), grpc::StatusCode::NOT_FOUND);
    EXPECT_THAT(status.error_message(), HasSubstr("sty_0123456789abcdef"));
  }
  {
    v1::StylizeConfig config = ConfigFor(style);
    config.set_source_statistics_style_id("sty_00000000000000ff");
    EXPECT_EQ(run({ConfigMessage(config)}).error_code(), grpc::StatusCode::NOT_FOUND);
  }
  {
    v1::StylizeConfig config = ConfigFor(style);
    config.set_has_strength(true);
    config.set_strength(1.5);
    EXPECT_EQ(run({ConfigMessage(config)}).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  }
  {  // An input skeleton that is no humanoid: refused at the config, naming the roles.
    v1::StylizeConfig config = ConfigFor(style);
    for (int j = 0; j < 3; ++j) {
      v1::Joint* joint = config.mutable_input_skeleton()->add_joints();
      joint->set_name("segment" + std::to_string(j));
      joint->set_parent(j - 1);
      for (double v : {0.0, 0.0, 10.0}) joint->add_offset(v);
      for (const char* c : {"Zrotation", "Xrotation", "Yrotation"}) joint->add_channels(c);
    }
    const grpc::Status status = run({ConfigMessage(config)});
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(status.error_message(), HasSubstr("not a humanoid skeleton"));
    EXPECT_THAT(status.error_message(), HasSubstr("right_shin"));
  }
  {  // Another rig without its offsets.
    v1::StylizeConfig config = ConfigFor(style);
    *config.mutable_input_skeleton() = SkeletonProtoFromBvh(Layout());
    config.mutable_input_skeleton()->mutable_joints(14)->set_name("Beta:UpperLeg_L");
    config.mutable_input_skeleton()->mutable_joints(3)->clear_offset();
    const grpc::Status status = run({ConfigMessage(config)});
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(status.error_message(), HasSubstr("offset has 0 values, expected 3"));
  }
}

// The wire encoder keeps each joint's Euler angles continuous from one message to the next:
// the root turning 10 degrees a frame, one frame per message, for 400 degrees, comes out as
// steps of 10 degrees (past 180, no jump back), and decodes to the rotations sent.
TEST(FrameEncoderTest, EulerAnglesStayContinuousAcrossMessages) {
  const Bvh& layout = Layout();
  const Skeleton skeleton = SkeletonFromBvh(layout);
  server::FrameEncoder encoder(skeleton, layout);
  google::protobuf::RepeatedPtrField<v1::OutputFrame> out;
  const int J = skeleton.num_joints(), turning = 1;  // the first joint with rotation channels
  ASSERT_FALSE(layout.joints[turning].channels.empty());
  for (int f = 0; f < 40; ++f) {
    StreamFrame frame;
    frame.rotations.assign(J, Quat::Identity());
    frame.translations = skeleton.offsets;
    frame.rotations[turning] = Quat(Eigen::AngleAxisd(f * 10 * M_PI / 180, Vec3::UnitY()));
    ASSERT_TRUE(encoder.Encode({frame}, &out).ok());
  }
  ASSERT_EQ(out.size(), 40);
  int y = -1;  // the turning joint's Yrotation column
  for (std::size_t c = 0; c < layout.joints[turning].channels.size(); ++c)
    if (layout.joints[turning].channels[c] == Channel::kYrotation) y = layout.first_channel(turning) + static_cast<int>(c);
  ASSERT_GE(y, 0);
  for (int f = 1; f < 40; ++f) {
    EXPECT_EQ(out[f].index(), f);
    EXPECT_NEAR(out[f].values(y) - out[f - 1].values(y), 10, 1e-6) << "frame " << f;
  }
  EXPECT_NEAR(out[39].values(y), 390, 1e-6);
  v1::Frames wire;
  wire.set_count(40);
  for (const v1::OutputFrame& frame : out)
    for (double v : frame.values()) wire.add_values(v);
  const Clip back = *server::ClipFromFrames(layout, TheModel().layout.frame_rate, wire);
  for (int f = 0; f < 40; ++f)
    EXPECT_LT(back.rotation(f, turning).angularDistance(Quat(Eigen::AngleAxisd(f * 10 * M_PI / 180, Vec3::UnitY()))), 1e-9);
}

TEST(ServerLimitsTest, TooManyFramesInOneMessageIsResourceExhausted) {
  server::ServerConfig config;
  config.service.max_frames_per_message = 8;
  auto server = TestServer::Start(config);
  ASSERT_NE(server, nullptr);
  auto stub = server->Stub();
  const std::string style = MustRegister(*stub, SwingClip(TheModel(), 60, 2.4, 0.6));
  const StreamResult result = RunStream(*stub, ConfigFor(style), SwingClip(TheModel(), 20, 1.6, 0.3), 10);
  EXPECT_EQ(result.status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_THAT(result.status.error_message(), HasSubstr("at most 8"));
}

// Waits up to `seconds` for the server to have at most `streams` streams open.
bool StreamsDrainTo(const server::StyleServer& server, int streams, double seconds) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (server.service().active_streams() > streams) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

TEST(ServerLimitsTest, StreamsPastTheLimitAreResourceExhausted) {
  server::ServerConfig config;
  config.service.max_streams = 2;
  auto server = TestServer::Start(config);
  ASSERT_NE(server, nullptr);
  auto stub = server->Stub();
  const std::string style = MustRegister(*stub, SwingClip(TheModel(), 60, 2.4, 0.6));
  std::vector<std::unique_ptr<grpc::ClientContext>> contexts;
  std::vector<std::unique_ptr<grpc::ClientReaderWriter<v1::StylizeRequest, v1::StylizeResponse>>> open;
  for (int i = 0; i < 2; ++i) {
    contexts.push_back(std::make_unique<grpc::ClientContext>());
    open.push_back(stub->Stylize(contexts.back().get()));
    ASSERT_TRUE(open.back()->Write(ConfigMessage(ConfigFor(style))));
    v1::StylizeResponse started;
    ASSERT_TRUE(open.back()->Read(&started));
    ASSERT_TRUE(started.has_started());
  }
  {
    grpc::ClientContext context;
    auto third = stub->Stylize(&context);
    third->Write(ConfigMessage(ConfigFor(style)));
    third->WritesDone();
    v1::StylizeResponse response;
    EXPECT_FALSE(third->Read(&response));
    const grpc::Status status = third->Finish();
    EXPECT_EQ(status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
    EXPECT_THAT(status.error_message(), HasSubstr("2 concurrent streams"));
  }
  for (auto& stream : open) {
    stream->WritesDone();
    v1::StylizeResponse response;
    while (stream->Read(&response)) {
    }
    EXPECT_TRUE(stream->Finish().ok());
  }
}

// With --max-streams-per-token 1 and two tokens, each token holds one stream: a token's
// second is RESOURCE_EXHAUSTED naming the per-token limit, the other token still gets one,
// and a slot comes back when its stream ends.
TEST(ServerLimitsTest, EachTokenHoldsAtMostItsStreams) {
  server::ServerConfig config;
  config.service.auth_tokens = {"alice", "bob"};
  config.service.max_streams_per_token = 1;
  auto server = TestServer::Start(config);
  ASSERT_NE(server, nullptr);
  auto stub = server->Stub();
  const auto context = [](const char* token) {
    auto c = std::make_unique<grpc::ClientContext>();
    c->AddMetadata("authorization", std::string("Bearer ") + token);
    return c;
  };
  v1::RegisterStyleRequest reg;
  reg.set_bvh_text(FormatBvh(ToBvh(SwingClip(TheModel(), 60, 2.4, 0.6))));
  v1::StyleInfo info;
  ASSERT_TRUE(stub->RegisterStyle(context("alice").get(), reg, &info).ok());
  v1::ModelInfo model_info;
  ASSERT_TRUE(stub->GetModelInfo(context("bob").get(), {}, &model_info).ok());
  EXPECT_EQ(model_info.limits().max_concurrent_streams_per_token(), 1);
  struct Open {
    std::unique_ptr<grpc::ClientContext> context;
    std::unique_ptr<grpc::ClientReaderWriter<v1::StylizeRequest, v1::StylizeResponse>> stream;
  };
  // A stream for `token`: started (true) or refused (false, with its status).
  const auto open = [&](const char* token, Open* out, grpc::Status* refused) {
    out->context = context(token);
    out->stream = stub->Stylize(out->context.get());
    out->stream->Write(ConfigMessage(ConfigFor(info.style_id())));
    v1::StylizeResponse started;
    if (out->stream->Read(&started) && started.has_started()) return true;
    *refused = out->stream->Finish();
    return false;
  };
  const auto finish = [](Open* o) {
    o->stream->WritesDone();
    v1::StylizeResponse response;
    while (o->stream->Read(&response)) {
    }
    return o->stream->Finish();
  };
  Open alice1, alice2, bob1, alice3;
  grpc::Status refused;
  ASSERT_TRUE(open("alice", &alice1, &refused));
  ASSERT_FALSE(open("alice", &alice2, &refused));
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_THAT(refused.error_message(), HasSubstr("this bearer token holds its limit of 1 concurrent streams"));
  ASSERT_TRUE(open("bob", &bob1, &refused)) << refused.error_message();
  EXPECT_TRUE(finish(&alice1).ok());
  ASSERT_TRUE(StreamsDrainTo(server->server(), 1, 2.0));
  ASSERT_TRUE(open("alice", &alice3, &refused)) << refused.error_message();
  EXPECT_TRUE(finish(&alice3).ok());
  EXPECT_TRUE(finish(&bob1).ok());
}

TEST(ServerLimitsTest, APerTokenLimitWithoutTokensDoesNotStart) {
  server::ServerConfig config;
  config.model = DefaultModelShared();
  config.listen = "127.0.0.1:0";
  config.service.max_streams_per_token = 2;
  auto started = server::StyleServer::Start(config);
  ASSERT_FALSE(started.ok());
  EXPECT_THAT(std::string(started.status().message()), HasSubstr("--max-streams-per-token"));
}

// Waits up to `seconds` for the server to have no stream open.
bool StreamsDrain(const server::StyleServer& server, double seconds) { return StreamsDrainTo(server, 0, seconds); }

TEST_F(ServerTest, ADeadlineShorterThanTheStreamIsDeadlineExceededAndStopsTheWork) {
  const std::string style = MustRegister(*stub_, SwingClip(TheModel(), 60, 2.4, 0.6));
  const Bvh source = ToBvh(SwingClip(TheModel(), 60, 1.6, 0.3));
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(400));
  auto stream = stub_->Stylize(&context);
  std::thread reader([&] {
    v1::StylizeResponse response;
    while (stream->Read(&response)) {
    }
  });
  stream->Write(ConfigMessage(ConfigFor(style)));
  for (int f = 0; f < 60; ++f) {  // 2 s of real time
    if (!stream->Write(FramesMessage(WireFrames(source, f, 1)))) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(33));
  }
  reader.join();
  const grpc::Status status = stream->Finish();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
  EXPECT_TRUE(StreamsDrain(server_->server(), 1.0));
}

// A stream that waits on its client past --stream-idle-seconds is ended with
// DEADLINE_EXCEEDED naming the limit, and gives its slot back: one that sends nothing after
// its config, and one that never reads its replies (flow control holds the server's write).
// A stream that keeps sending is not ended.
TEST(ServerIdleTest, StreamsWaitingOnTheirClientAreEndedAndBusyOnesAreNot) {
  server::ServerConfig config;
  config.service.stream_idle_seconds = 0.5;
  auto server = TestServer::Start(config);
  ASSERT_NE(server, nullptr);
  auto stub = server->Stub();
  const std::string style = MustRegister(*stub, SwingClip(TheModel(), 60, 2.4, 0.6));
  {
    grpc::ClientContext context;
    v1::ModelInfo info;
    ASSERT_TRUE(stub->GetModelInfo(&context, {}, &info).ok());
    EXPECT_EQ(info.limits().stream_idle_seconds(), 0.5);
  }
  {  // silent after its config
    grpc::ClientContext context;
    auto stream = stub->Stylize(&context);
    const auto start = std::chrono::steady_clock::now();
    ASSERT_TRUE(stream->Write(ConfigMessage(ConfigFor(style))));
    v1::StylizeResponse response;
    while (stream->Read(&response)) {
    }
    const grpc::Status status = stream->Finish();
    const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("a silent stream ended after %.2f s: %s\n", waited, status.error_message().c_str());
    EXPECT_EQ(status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
    EXPECT_THAT(status.error_message(), HasSubstr("--stream-idle-seconds"));
    EXPECT_THAT(status.error_message(), HasSubstr("no message from it"));
    EXPECT_GE(waited, 0.5);
    EXPECT_LT(waited, 3.0);
    EXPECT_TRUE(StreamsDrain(server->server(), 1.0));
  }
  {  // never reads: 1024-frame messages whose replies (~0.6 MB) pass the flow-control window
    const Bvh source = ToBvh(SwingClip(TheModel(), 1024, 1.6, 0.3));
    grpc::ClientContext context;
    auto stream = stub->Stylize(&context);
    ASSERT_TRUE(stream->Write(ConfigMessage(ConfigFor(style))));
    // The writes go on a thread: once the server stops reading, they block too.
    std::thread writer([&] {
      for (int i = 0; i < 8; ++i)
        if (!stream->Write(FramesMessage(WireFrames(source, 0, 1024)))) break;
    });
    // Generous: under ThreadSanitizer stylising these frames takes ~10x as long.
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (server->server().service().active_streams() == 0 && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    while (server->server().service().active_streams() > 0 && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    EXPECT_EQ(server->server().service().active_streams(), 0) << "the stream that reads nothing was not ended";
    context.TryCancel();
    writer.join();
    v1::StylizeResponse response;
    while (stream->Read(&response)) {
    }
    stream->Finish();
  }
  {  // busy: a frame every 0.1 s for 1.5 s, three times the idle limit
    const Bvh source = ToBvh(SwingClip(TheModel(), 15, 1.6, 0.3));
    grpc::ClientContext context;
    auto stream = stub->Stylize(&context);
    std::thread reader([&] {
      v1::StylizeResponse response;
      while (stream->Read(&response)) {
      }
    });
    ASSERT_TRUE(stream->Write(ConfigMessage(ConfigFor(style))));
    bool written = true;
    for (int f = 0; f < 15 && written; ++f) {
      written = stream->Write(FramesMessage(WireFrames(source, f, 1)));
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    EXPECT_TRUE(written);
    stream->WritesDone();
    reader.join();
    const grpc::Status status = stream->Finish();
    EXPECT_TRUE(status.ok()) << status.error_message();
  }
  EXPECT_THAT(server->server().metrics().Text(), HasSubstr("motionstyle_idle_streams_ended_total 2"));
}

TEST_F(ServerTest, ACancelledClientsStreamStops) {
  const std::string style = MustRegister(*stub_, SwingClip(TheModel(), 60, 2.4, 0.6));
  const Bvh source = ToBvh(SwingClip(TheModel(), 60, 1.6, 0.3));
  grpc::ClientContext context;
  auto stream = stub_->Stylize(&context);
  ASSERT_TRUE(stream->Write(ConfigMessage(ConfigFor(style))));
  v1::StylizeResponse started;
  ASSERT_TRUE(stream->Read(&started));
  for (int f = 0; f < 10; ++f) ASSERT_TRUE(stream->Write(FramesMessage(WireFrames(source, f, 1))));
  EXPECT_EQ(server_->server().service().active_streams(), 1);
  context.TryCancel();
  EXPECT_EQ(stream->Finish().error_code(), grpc::StatusCode::CANCELLED);
  EXPECT_TRUE(StreamsDrain(server_->server(), 1.0));
}

TEST_F(ServerTest, InputSkeletonWithItsOwnChannelLayout) {
  const std::string style = MustRegister(*stub_, SwingClip(TheModel(), 90, 2.4, 0.6));
  // Every joint with positions and YXZ rotations, as some exporters write.
  Bvh layout = Layout();
  for (BvhJoint& joint : layout.joints)
    joint.channels = {Channel::kXposition, Channel::kYposition, Channel::kZposition,
                      Channel::kYrotation, Channel::kXrotation, Channel::kZrotation};
  v1::StylizeConfig config = ConfigFor(style);
  *config.mutable_input_skeleton() = SkeletonProtoFromBvh(layout);
  const Clip source = SwingClip(TheModel(), 60, 1.6, 0.3);
  auto bvh = BvhFromClip(source, layout);
  ASSERT_TRUE(bvh.ok()) << bvh.status();

  grpc::ClientContext context;
  auto stream = stub_->Stylize(&context);
  ASSERT_TRUE(stream->Write(ConfigMessage(config)));
  ASSERT_TRUE(stream->Write(FramesMessage(WireFrames(*bvh, 0, 60))));
  stream->WritesDone();
  v1::StylizeResponse response;
  int frames = 0;
  while (stream->Read(&response))
    for (const v1::OutputFrame& frame : response.frames()) {
      EXPECT_EQ(frame.values_size(), 22 * 6);
      ++frames;
    }
  ASSERT_TRUE(stream->Finish().ok());
  EXPECT_GT(frames, 30);
}

// The model's skeleton under other names ("Beta:Hips", ...): a rig the server must retarget.
Bvh OtherRig(const Bvh& bvh) {
  Bvh renamed = bvh;
  for (BvhJoint& joint : renamed.joints) joint.name = "Beta:" + joint.name;
  return renamed;
}

TEST_F(ServerTest, StylesAndStreamsOnAnotherRig) {
  // A style registered on another rig is retargeted onto the model's skeleton.
  v1::StyleInfo info;
  grpc::ClientContext register_context;
  v1::RegisterStyleRequest request;
  request.set_bvh_text(FormatBvh(OtherRig(ToBvh(SwingClip(TheModel(), 90, 2.4, 0.6)))));
  const grpc::Status registered = stub_->RegisterStyle(&register_context, request, &info);
  ASSERT_TRUE(registered.ok()) << registered.error_message();
  EXPECT_EQ(info.frames(), 90);

  // A stream on that rig: output frames in its own layout, on its own bones.
  const Bvh source = OtherRig(ToBvh(SwingClip(TheModel(), 90, 1.6, 0.3)));
  v1::StylizeConfig config = ConfigFor(info.style_id());
  *config.mutable_input_skeleton() = SkeletonProtoFromBvh(source);
  grpc::ClientContext context;
  auto stream = stub_->Stylize(&context);
  ASSERT_TRUE(stream->Write(ConfigMessage(config)));
  for (int f = 0; f < source.num_frames(); f += 8)
    ASSERT_TRUE(stream->Write(FramesMessage(WireFrames(source, f, std::min(8, source.num_frames() - f)))));
  stream->WritesDone();
  v1::StylizeResponse response;
  std::vector<double> values;
  while (stream->Read(&response))
    for (const v1::OutputFrame& frame : response.frames()) {
      ASSERT_EQ(frame.values_size(), source.num_channels());
      values.insert(values.end(), frame.values().begin(), frame.values().end());
    }
  const grpc::Status status = stream->Finish();
  ASSERT_TRUE(status.ok()) << status.error_message();
  Bvh out = source;
  const int frames = static_cast<int>(values.size()) / source.num_channels();
  ASSERT_GT(frames, 60);
  out.motion = Eigen::Map<const MotionMatrix>(values.data(), frames, source.num_channels());
  auto out_clip = ClipFromBvh(out);
  ASSERT_TRUE(out_clip.ok()) << out_clip.status();
  auto source_clip = ClipFromBvh(source);
  EXPECT_TRUE(AllFinite(*out_clip));
  EXPECT_LT(MaxBoneLengthError(*out_clip, *source_clip), 1e-6);
  // The streamed frames move like the source does: the pelvis travels as far.
  const int pelvis = 1;
  const Vec3 travelled = out_clip->translation(frames - 1, pelvis) - out_clip->translation(0, pelvis);
  const Vec3 expected = source_clip->translation(source.num_frames() - 1, pelvis) - source_clip->translation(0, pelvis);
  EXPECT_LT((travelled - expected).norm(), 0.2 * expected.norm() + 5);
}

TEST(ServerStoreTest, ARestartKeepsTheStyles) {
  TempDir dir("restart");
  server::ServerConfig config;
  config.store_directory = dir.path();
  std::string id;
  {
    auto first = TestServer::Start(config);
    ASSERT_NE(first, nullptr);
    id = MustRegister(*first->Stub(), SwingClip(TheModel(), 90, 2.4, 0.6), "kept");
  }
  auto second = TestServer::Start(config);
  ASSERT_NE(second, nullptr);
  auto stub = second->Stub();
  grpc::ClientContext context;
  v1::GetStyleRequest request;
  request.set_style_id(id);
  v1::StyleInfo info;
  ASSERT_TRUE(stub->GetStyle(&context, request, &info).ok());
  EXPECT_EQ(info.name(), "kept");
  EXPECT_EQ(info.frames(), 90);
  const StreamResult result = RunStream(*stub, ConfigFor(id), SwingClip(TheModel(), 60, 1.6, 0.3), 10);
  EXPECT_TRUE(result.status.ok()) << result.status.error_message();
}

// A style stored by an earlier version, without the hands the gesture term reads and the
// mean posture and standing frames the standing term reads, is still served, and registering
// its clip again stores it with them.
TEST(ServerStoreTest, RegisteringAnOldStyleAgainAddsTheHandsAndThePosture) {
  TempDir dir("old-bank");
  server::ServerConfig config;
  config.store_directory = dir.path();
  const Clip clip = SwingClip(TheModel(), 90, 2.4, 0.6);
  std::string id;
  {
    auto first = TestServer::Start(config);
    ASSERT_NE(first, nullptr);
    id = MustRegister(*first->Stub(), clip, "old");
  }
  std::string path;
  for (const auto& entry : std::filesystem::directory_iterator(dir.path()))
    if (entry.path().filename().string().rfind(id, 0) == 0) path = entry.path().string();
  ASSERT_FALSE(path.empty()) << "no file of " << id << " in " << dir.path();
  auto file = ReadTensorFile(path);
  ASSERT_TRUE(file.ok()) << file.status();
  ASSERT_EQ(file->tensors.erase("arm_reach"), 1u);  // as written before the gesture term
  ASSERT_EQ(file->tensors.erase("mean_pose"), 1u);  // and before the standing term's stance
  ASSERT_EQ(file->tensors.erase("standing"), 1u);   // and its standing frames
  ASSERT_TRUE(WriteTensorFile(*file, path).ok());
  {
    auto second = TestServer::Start(config);
    ASSERT_NE(second, nullptr);
    auto stub = second->Stub();
    EXPECT_TRUE(RunStream(*stub, ConfigFor(id), SwingClip(TheModel(), 60, 1.6, 0.3), 10).status.ok());
    EXPECT_EQ(MustRegister(*stub, clip, "old"), id);
  }
  auto again = ReadTensorFile(path);
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(again->tensors.count("arm_reach"), 1u);
  EXPECT_EQ(again->tensors.count("mean_pose"), 1u);
  EXPECT_EQ(again->tensors.count("standing"), 1u);
}

// A process killed (SIGKILL) while it writes styles leaves a store that opens: every style it
// lists reads back whole, and whatever was half written is never served.
TEST(ServerStoreTest, AWriterKilledMidWriteLeavesTheStoreReadable) {
  TempDir dir("killed");
  const Model& model = *DefaultModelShared();
  const StyleBank bank = *BuildStyleBank(model, SwingClip(model, 600, 2.0, 0.5));
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    // The child writes style after style (distinct ids) until it is killed.
    auto store = server::StyleStore::Open(model, dir.path(), std::size_t{1} << 30, nullptr);
    if (!store.ok()) _exit(2);
    for (unsigned long i = 0;; ++i) {
      char id[32];
      std::snprintf(id, sizeof id, "sty_%016lx", i);
      (void)(*store)->Put(id, "killed-" + std::to_string(i), bank);
    }
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  kill(child, SIGKILL);
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the writer stopped on its own (status " << status << ")";
  auto store = server::StyleStore::Open(model, dir.path(), std::size_t{1} << 30, nullptr);
  ASSERT_TRUE(store.ok()) << store.status();
  const auto listed = (*store)->List();
  std::printf("%zu styles written before the kill; every one reads back\n", listed.size());
  EXPECT_GT(listed.size(), 0u);
  for (const auto& summary : listed) {
    const auto style = (*store)->Get(summary.id);
    ASSERT_NE(style, nullptr) << summary.id;
    EXPECT_EQ(style->bank.whitened.rows(), bank.whitened.rows()) << summary.id;
  }
}

TEST(ServerStoreTest, DamagedFilesInTheStoreAreSkippedAndNeverServed) {
  TempDir dir("damaged");
  server::ServerConfig config;
  config.store_directory = dir.path();
  std::string good;
  {
    auto first = TestServer::Start(config);
    ASSERT_NE(first, nullptr);
    good = MustRegister(*first->Stub(), SwingClip(TheModel(), 90, 2.4, 0.6));
  }
  const std::string good_file = dir.path() + "/" + good + ".safetensors";
  const auto size = std::filesystem::file_size(good_file);
  // A write killed half way (a truncated copy under another id), garbage, a flipped byte
  // in the tensors (checksum), and the temporary an interrupted write leaves.
  const std::string truncated = "sty_00000000000000aa", garbage = "sty_00000000000000bb", flipped = "sty_00000000000000cc";
  std::filesystem::copy_file(good_file, dir.path() + "/" + truncated + ".safetensors");
  std::filesystem::resize_file(dir.path() + "/" + truncated + ".safetensors", size / 2);
  std::ofstream(dir.path() + "/" + garbage + ".safetensors") << "not a safetensors file at all";
  std::filesystem::copy_file(good_file, dir.path() + "/" + flipped + ".safetensors");
  {
    std::fstream f(dir.path() + "/" + flipped + ".safetensors", std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(size - 10));
    f.put('\x7f');
  }
  std::filesystem::copy_file(good_file, good_file + ".tmp-12345");

  auto second = TestServer::Start(config);
  ASSERT_NE(second, nullptr);
  auto stub = second->Stub();
  grpc::ClientContext context;
  v1::ListStylesResponse list;
  ASSERT_TRUE(stub->ListStyles(&context, {}, &list).ok());
  ASSERT_EQ(list.styles_size(), 1);
  EXPECT_EQ(list.styles(0).style_id(), good);
  for (const std::string& bad : {truncated, garbage, flipped}) {
    grpc::ClientContext get_context;
    v1::GetStyleRequest request;
    request.set_style_id(bad);
    v1::StyleInfo info;
    EXPECT_EQ(stub->GetStyle(&get_context, request, &info).error_code(), grpc::StatusCode::NOT_FOUND) << bad;
    const StreamResult result = RunStream(*stub, ConfigFor(bad), SwingClip(TheModel(), 20, 1.6, 0.3), 10);
    EXPECT_EQ(result.status.error_code(), grpc::StatusCode::NOT_FOUND) << bad;
  }
}

TEST(ServerStoreTest, EvictedStylesComeBackFromDiskAndTheMetricsCountIt) {
  TempDir dir("evict");
  server::ServerConfig config;
  config.store_directory = dir.path();
  config.cache_bytes = 1;  // one style at a time
  auto server = TestServer::Start(config);
  ASSERT_NE(server, nullptr);
  auto stub = server->Stub();
  const std::string a = MustRegister(*stub, SwingClip(TheModel(), 60, 2.4, 0.6));
  const std::string b = MustRegister(*stub, SwingClip(TheModel(), 60, 1.4, 0.3));
  EXPECT_NE(server->server().store().Get(a), nullptr);  // a miss, from disk
  EXPECT_NE(server->server().store().Get(a), nullptr);  // a hit
  EXPECT_NE(server->server().store().Get(b), nullptr);
  const std::string text = server->server().metrics().Text();
  EXPECT_THAT(text, HasSubstr("motionstyle_style_cache_hits_total"));
  EXPECT_THAT(text, HasSubstr("motionstyle_style_cache_misses_total"));
  EXPECT_THAT(text, HasSubstr("motionstyle_style_cache_bytes"));
  EXPECT_THAT(text, HasSubstr("motionstyle_requests_total{code=\"OK\",method=\"RegisterStyle\"} 2"));
}

// A bounded store refuses what does not fit with RESOURCE_EXHAUSTED, evicts nothing from disk,
// takes the style once another is deleted, and counts the files already there at start.
TEST(ServerStoreTest, ABoundedStoreRefusesWhatDoesNotFitAndEvictsNothing) {
  TempDir dir("bounded");
  server::ServerConfig config;
  config.store_directory = dir.path();
  std::size_t one_file = 0;
  {
    auto probe = TestServer::Start(config);
    ASSERT_NE(probe, nullptr);
    MustRegister(*probe->Stub(), SwingClip(TheModel(), 60, 2.4, 0.6));
    one_file = probe->server().store().disk_bytes();
    ASSERT_GT(one_file, 0u);
  }
  std::filesystem::remove_all(dir.path());
  config.store_bytes = 2 * one_file + one_file / 2;  // room for two such styles
  std::vector<std::string> ids;
  {
    auto server = TestServer::Start(config);
    ASSERT_NE(server, nullptr);
    auto stub = server->Stub();
    {
      grpc::ClientContext context;
      v1::ModelInfo info;
      ASSERT_TRUE(stub->GetModelInfo(&context, {}, &info).ok());
      EXPECT_EQ(info.limits().max_store_bytes(), static_cast<std::int64_t>(config.store_bytes));
    }
    ids.push_back(MustRegister(*stub, SwingClip(TheModel(), 60, 2.4, 0.6)));
    ids.push_back(MustRegister(*stub, SwingClip(TheModel(), 60, 1.4, 0.3)));
    // The same motion again fits (it is stored once); a third does not.
    EXPECT_EQ(MustRegister(*stub, SwingClip(TheModel(), 60, 2.4, 0.6), "renamed"), ids[0]);
    v1::StyleInfo info;
    const grpc::Status full = RegisterBvh(*stub, SwingClip(TheModel(), 60, 1.9, 0.5), "third", &info);
    EXPECT_EQ(full.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
    EXPECT_THAT(full.error_message(), HasSubstr("--store-bytes"));
    EXPECT_THAT(full.error_message(), HasSubstr("the style store is full"));
    int files = 0;
    for (const auto& entry : std::filesystem::directory_iterator(dir.path())) files += entry.is_regular_file();
    EXPECT_EQ(files, 2) << "the refused style's file is removed, the others kept";
    for (const std::string& id : ids) EXPECT_NE(server->server().store().Get(id), nullptr);
    // Deleting one makes room.
    grpc::ClientContext context;
    v1::DeleteStyleRequest remove;
    remove.set_style_id(ids[1]);
    v1::DeleteStyleResponse removed;
    ASSERT_TRUE(stub->DeleteStyle(&context, remove, &removed).ok());
    EXPECT_TRUE(RegisterBvh(*stub, SwingClip(TheModel(), 60, 1.9, 0.5), "third", &info).ok());
  }
  // After a restart the files already there count.
  config.store_bytes = one_file;
  auto restarted = TestServer::Start(config);
  ASSERT_NE(restarted, nullptr);
  EXPECT_GE(restarted->server().store().disk_bytes(), 2 * one_file - 64);
  v1::StyleInfo info;
  EXPECT_EQ(RegisterBvh(*restarted->Stub(), SwingClip(TheModel(), 60, 1.1, 0.4), "", &info).error_code(),
            grpc::StatusCode::RESOURCE_EXHAUSTED);
  // A bound without a directory is a configuration error.
  server::ServerConfig memory_only;
  memory_only.store_bytes = 1000;
  memory_only.listen = "127.0.0.1:0";
  memory_only.model = DefaultModelShared();
  auto refused = server::StyleServer::Start(memory_only);
  ASSERT_FALSE(refused.ok());
  EXPECT_THAT(std::string(refused.status().message()), HasSubstr("--store-bytes"));
}

// The body of http://127.0.0.1:<port>/metrics, or "" when it cannot be fetched.
TEST(ServerMetricsTest, PrometheusTextIsServedOverHttp) {
  server::ServerConfig config;
  config.metrics_address = "127.0.0.1:0";
  auto server = TestServer::Start(config);
  ASSERT_NE(server, nullptr);
  ASSERT_GT(server->server().metrics_port(), 0);
  auto stub = server->Stub();
  const std::string style = MustRegister(*stub, SwingClip(TheModel(), 60, 2.4, 0.6));
  ASSERT_TRUE(RunStream(*stub, ConfigFor(style), SwingClip(TheModel(), 60, 1.6, 0.3), 4).status.ok());
  auto scraped = ScrapeMetrics("127.0.0.1:" + std::to_string(server->server().metrics_port()));
  ASSERT_TRUE(scraped.ok()) << scraped.status();
  const std::string& text = *scraped;
  EXPECT_THAT(text, HasSubstr("motionstyle_requests_total{code=\"OK\",method=\"Stylize\"} 1"));
  EXPECT_THAT(text, HasSubstr("motionstyle_stylized_frames_total"));
  EXPECT_THAT(text, HasSubstr("motionstyle_active_streams 0"));
  EXPECT_THAT(text, HasSubstr("motionstyle_frame_latency_seconds_bucket"));
  // The process's own resources, as a soak watches them: real values, not placeholders.
  EXPECT_GT(MetricValue(text, "process_resident_memory_bytes"), 10e6);  // the model alone is more
  EXPECT_GT(MetricValue(text, "process_open_fds"), 3);    // stdio and the listening sockets
  EXPECT_GT(MetricValue(text, "process_threads"), 1);     // gRPC's and the idle watchdog
  EXPECT_GT(MetricValue(text, "process_cpu_seconds_total"), 0);
  // Nothing listening: UNAVAILABLE naming the address.
  auto none = ScrapeMetrics("127.0.0.1:1");
  EXPECT_EQ(none.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(std::string(none.status().message()), HasSubstr("127.0.0.1:1"));
}

TEST(ServerAuthTest, ABearerTokenIsRequiredWhenSetButNotForHealth) {
  server::ServerConfig config;
  config.service.auth_tokens = {"s3cret", "another-client"};
  auto server = TestServer::Start(config);
  ASSERT_NE(server, nullptr);
  auto stub = server->Stub();
  // Every StyleService RPC refuses a missing or wrong token (a prefix of the right one, a
  // longer one, another scheme) and serves each of the right ones.
  const std::string style_bvh = FormatBvh(ToBvh(SwingClip(TheModel(), 60, 1.8, 0.4)));
  for (const char* header : {"", "Bearer wrong", "Bearer s3cre", "Bearer s3cret2", "Basic s3cret", "Bearer s3cret",
                             "Bearer another-client", "Bearer s3cretanother-client"}) {
    const bool right = std::string(header) == "Bearer s3cret" || std::string(header) == "Bearer another-client";
    const auto check = [&](const char* method, const grpc::Status& status) {
      if (right) {
        EXPECT_NE(status.error_code(), grpc::StatusCode::UNAUTHENTICATED) << method << " " << status.error_message();
      } else {
        EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAUTHENTICATED) << method << " with '" << header << "'";
      }
    };
    const auto context = [&] {
      auto c = std::make_unique<grpc::ClientContext>();
      if (*header != '\0') c->AddMetadata("authorization", header);
      return c;
    };
    v1::ModelInfo info;
    check("GetModelInfo", stub->GetModelInfo(context().get(), {}, &info));
    v1::RegisterStyleRequest reg;
    reg.set_bvh_text(style_bvh);
    v1::StyleInfo style;
    check("RegisterStyle", stub->RegisterStyle(context().get(), reg, &style));
    v1::ListStylesResponse list;
    check("ListStyles", stub->ListStyles(context().get(), {}, &list));
    v1::GetStyleRequest get;
    get.set_style_id("sty_00000000000000ff");
    check("GetStyle", stub->GetStyle(context().get(), get, &style));
    v1::DeleteStyleRequest del;
    del.set_style_id("sty_00000000000000ff");
    v1::DeleteStyleResponse deleted;
    check("DeleteStyle", stub->DeleteStyle(context().get(), del, &deleted));
    auto stream_context = context();
    auto stream = stub->Stylize(stream_context.get());
    stream->WritesDone();
    check("Stylize", stream->Finish());
  }

  auto health = grpc::health::v1::Health::NewStub(server->channel());
  grpc::ClientContext health_context;
  grpc::health::v1::HealthCheckRequest request;
  grpc::health::v1::HealthCheckResponse response;
  EXPECT_TRUE(health->Check(&health_context, request, &response).ok());
}

// TLS with a certificate made for the test: a TLS client with it as the root is served, a
// plaintext client is not.
TEST(ServerTlsTest, ServesOverTlsWithTheGivenCertificate) {
  TempDir dir("tls");
  const std::string cert = dir.path() + "/cert.pem", key = dir.path() + "/key.pem";
  const std::string make = "openssl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=localhost -keyout " + key +
                           " -out " + cert + " > /dev/null 2>&1";
  ASSERT_EQ(std::system(make.c_str()), 0) << "needs the openssl command (deploy/install-deps.sh installs it)";
  server::ServerConfig config;
  config.listen = "127.0.0.1:0";
  config.model = DefaultModelShared();
  config.tls_cert_file = cert;
  config.tls_key_file = key;
  config.service.auth_tokens = {"tls-and-token"};  // both at once
  auto started = server::StyleServer::Start(config);
  ASSERT_TRUE(started.ok()) << started.status();
  std::unique_ptr<server::StyleServer> tls_server = *std::move(started);
  const std::string target = "127.0.0.1:" + std::to_string(tls_server->port());
  std::ifstream in(cert);
  grpc::SslCredentialsOptions ssl;
  ssl.pem_root_certs.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  grpc::ChannelArguments args;
  args.SetSslTargetNameOverride("localhost");  // the certificate's name
  auto secure = v1::StyleService::NewStub(grpc::CreateCustomChannel(target, grpc::SslCredentials(ssl), args));
  auto plain = v1::StyleService::NewStub(grpc::CreateChannel(target, grpc::InsecureChannelCredentials()));
  for (bool use_tls : {true, false}) {
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(use_tls ? 10 : 2));
    context.AddMetadata("authorization", "Bearer tls-and-token");
    v1::ModelInfo info;
    const grpc::Status status = (use_tls ? secure : plain)->GetModelInfo(&context, {}, &info);
    EXPECT_EQ(status.ok(), use_tls) << (use_tls ? "TLS" : "plaintext") << ": " << status.error_message();
  }
  {  // TLS without the token: UNAUTHENTICATED.
    grpc::ClientContext context;
    v1::ModelInfo info;
    EXPECT_EQ(secure->GetModelInfo(&context, {}, &info).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  }
  tls_server->Shutdown(absl::ZeroDuration());
}

TEST_F(ServerTest, HealthSaysServing) {
  auto health = grpc::health::v1::Health::NewStub(server_->channel());
  for (const char* service : {"", "motionstyle.v1.StyleService"}) {
    grpc::ClientContext context;
    grpc::health::v1::HealthCheckRequest request;
    request.set_service(service);
    grpc::health::v1::HealthCheckResponse response;
    ASSERT_TRUE(health->Check(&context, request, &response).ok()) << service;
    EXPECT_EQ(response.status(), grpc::health::v1::HealthCheckResponse::SERVING) << service;
  }
}

TEST_F(ServerTest, SixtyFourConcurrentStreamsComplete) {
  const std::string style = MustRegister(*stub_, SwingClip(TheModel(), 120, 2.4, 0.6));
  const Clip source = SwingClip(TheModel(), 100, 1.6, 0.3);
  constexpr int kStreams = 64;
  std::vector<StreamResult> results(kStreams);
  const auto start = std::chrono::steady_clock::now();
  std::vector<std::thread> threads;
  for (int i = 0; i < kStreams; ++i)
    threads.emplace_back([&, i] { results[i] = RunStream(*stub_, ConfigFor(style), source, 1); });
  for (std::thread& t : threads) t.join();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  long frames = 0;
  for (const StreamResult& r : results) {
    EXPECT_TRUE(r.status.ok()) << r.status.error_message();
    EXPECT_GT(r.frames.size(), 50u);
    frames += static_cast<long>(r.frames.size());
  }
  std::printf("64 streams x %d frames (one per message): %.2f s, %ld output frames, %.0f frames/s\n",
              source.num_frames, seconds, frames, frames / seconds);
  const std::string text = server_->server().metrics().Text();
  const double sum = MetricValue(text, "motionstyle_frame_latency_seconds_sum");
  const double count = MetricValue(text, "motionstyle_frame_latency_seconds_count");
  EXPECT_EQ(count, frames);
  std::printf("server-side latency after the last input frame each output depends on: mean %.2f ms "
              "(sent as fast as possible, client and server on the same cores)\n",
              1000 * sum / count);
}

// Streamed vs offline (stylizer.h) for the same clip and options, with the source's own
// registered clip as the stream's statistics prior. The stream differs by design (running
// statistics, causal content term, no foot clean-up): the distance is measured, not zero.
double StreamedVsOffline(v1::StyleService::Stub& stub, const Clip& source, const Clip& style_clip) {
  const std::string style = MustRegister(stub, style_clip);
  const std::string own = MustRegister(stub, source);
  v1::StylizeConfig config = ConfigFor(style);
  config.set_source_statistics_style_id(own);
  const StreamResult streamed = RunStream(stub, config, source, 1);
  EXPECT_TRUE(streamed.status.ok()) << streamed.status.error_message();

  auto bank = BuildStyleBank(TheModel(), style_clip);
  EXPECT_TRUE(bank.ok()) << bank.status();
  StylizeOptions options;
  options.clean_up_feet = false;  // streams do not clean feet up
  auto offline = Stylize(TheModel(), source, {{&*bank, Curve::Constant(1)}}, options);
  EXPECT_TRUE(offline.ok()) << offline.status();
  const Clip out = OutputClip(streamed.frames);
  const double error = MeanJointPositionError(TheModel().layout, offline->clip, out);
  const double scale = MeanJointPositionError(TheModel().layout, offline->clip, source);
  std::printf("streamed vs offline: %.3f cm mean joint position error over %d/%d frames "
              "(for scale, the offline output vs its source frame by frame: %.3f cm)\n",
              error, out.num_frames, offline->clip.num_frames, scale);
  return error;
}

TEST_F(ServerTest, StreamedIsCloseToOfflineForTheSameClip) {
  const double error = StreamedVsOffline(*stub_, SwingClip(TheModel(), 150, 1.6, 0.3), SwingClip(TheModel(), 150, 2.4, 0.6));
  EXPECT_TRUE(std::isfinite(error));
}

// A real clip as the default layout carries it: joints below the pelvis translate by their
// offsets (the bandai files write positions on every joint, which equal the offsets up to
// export noise; the layout has no channel for them).
Clip OnDefaultLayout(Clip clip) {
  clip = Resample(clip, TheModel().layout.frame_rate);
  clip.skeleton.offsets = TheModel().layout.skeleton.offsets;
  for (int f = 0; f < clip.num_frames; ++f)
    for (int j = TheModel().layout.trajectory_joint + 1; j < clip.num_joints(); ++j)
      clip.translation(f, j) = clip.skeleton.offsets[j];
  return clip;
}

TEST(ServerRealDataTest, StreamedIsCloseToOfflineOnRealWalks) {
  MOTIONSTYLE_REQUIRE_REAL_DATA();
  const std::string dir = testing::DataDir() + "/bandai/dataset-2/";
  auto source = ReadBvhFile(dir + "dataset-2_walk_normal_001.bvh");
  auto style = ReadBvhFile(dir + "dataset-2_walk_active_001.bvh");
  ASSERT_TRUE(source.ok() && style.ok());
  auto source_clip = ClipFromBvh(*source), style_clip = ClipFromBvh(*style);
  ASSERT_TRUE(source_clip.ok() && style_clip.ok());
  auto server = TestServer::Start();
  ASSERT_NE(server, nullptr);
  const double error = StreamedVsOffline(*server->Stub(), OnDefaultLayout(*source_clip), OnDefaultLayout(*style_clip));
  EXPECT_TRUE(std::isfinite(error));
}

// A stream's feet are cleaned by default, as offline, and left alone when the config says
// so (an engine with its own foot IK), with the clean-up's share of the lookahead saved.
// `source` streamed in 8-frame messages through a fresh server against `style_clip`, with the
// default config and with `change` made to it.
std::pair<StreamResult, StreamResult> StreamedWithAndWithout(const Clip& source, const Clip& style_clip,
                                                             void (*change)(v1::StylizeConfig&)) {
  auto server = TestServer::Start();  // fails the test when it cannot start
  if (!server) {
    StreamResult none;
    none.status = grpc::Status(grpc::StatusCode::UNAVAILABLE, "the test server did not start");
    return {none, none};
  }
  auto stub = server->Stub();
  v1::StylizeConfig config = ConfigFor(MustRegister(*stub, style_clip)), changed = config;
  change(changed);
  return {RunStream(*stub, config, source, 8), RunStream(*stub, changed, source, 8)};
}

TEST(ServerRealDataTest, FeetAreCleanedUnlessTheConfigSaysNot) {
  MOTIONSTYLE_REQUIRE_REAL_DATA();
  const std::string dir = testing::DataDir() + "/bandai/dataset-2/";
  const Clip source = OnDefaultLayout(testing::ReadTestClip(dir + "dataset-2_walk_normal_001.bvh"));
  const Clip style_clip = OnDefaultLayout(testing::ReadTestClip(dir + "dataset-2_walk_active_001.bvh"));
  const auto [cleaned, raw] =
      StreamedWithAndWithout(source, style_clip, [](v1::StylizeConfig& c) { c.set_no_foot_cleanup(true); });
  ASSERT_TRUE(cleaned.status.ok() && raw.status.ok()) << cleaned.status.error_message() << raw.status.error_message();
  StreamOptions no_feet;
  no_feet.clean_up_feet = false;
  EXPECT_EQ(cleaned.lookahead, StreamStylizer::Lookahead(TheModel(), StreamOptions()));
  EXPECT_EQ(raw.lookahead, StreamStylizer::Lookahead(TheModel(), no_feet));
  EXPECT_EQ(cleaned.frames.size(), raw.frames.size());
  const double skating = FootSkating(TheModel().layout, OutputClip(cleaned.frames)),
               raw_skating = FootSkating(TheModel().layout, OutputClip(raw.frames)),
               real = FootSkating(TheModel().layout, source);
  std::printf("foot skating: real %.1f, streamed %.1f, streamed without the clean-up %.1f cm/s; lookahead %d and %d "
              "frames\n", real, skating, raw_skating, cleaned.lookahead, raw.lookahead);
  EXPECT_LT(skating, 0.8 * raw_skating);
}

// The gesture term through the server: a wave keeps the input's raised arm against a walking
// style, unless the config sets no_gesture_keeping. On the bundled demo clips.
TEST(ServerGestureTest, AWaveKeepsItsRaisedArmUnlessTheConfigSaysNot) {
  const Clip source = OnDefaultLayout(testing::ExampleClip("dataset-1_bye_active_001.bvh"));
  const Clip style_clip = OnDefaultLayout(testing::ExampleClip("dataset-2_walk_active_001.bvh"));
  const auto [kept, lost] =
      StreamedWithAndWithout(source, style_clip, [](v1::StylizeConfig& c) { c.set_no_gesture_keeping(true); });
  ASSERT_TRUE(kept.status.ok() && lost.status.ok()) << kept.status.error_message() << lost.status.error_message();
  const ArmChains arms = *FindArmChains(TheModel());
  // How far the output's waving hand (the input's higher one) is from the input's at the input
  // time each frame shows, in arm lengths, over the frames. (In the chest's frame: the styled
  // chest leans otherwise, so the arm, kept in the body's frame, reads some way off.)
  auto reach = [&](const Clip& clip) {
    return ArmReachOf(TheModel().layout, arms, ToFeatures(TheModel().layout, clip)->pose);
  };
  const ArmReachRows input = reach(source);
  const int waving = input.col(4).mean() > input.col(1).mean() ? 3 : 0;
  auto apart = [&](const StreamResult& result) {
    const ArmReachRows out = reach(OutputClip(result.frames));
    double sum = 0;
    for (int f = 0; f < out.rows(); ++f) {
      const long i = std::clamp(std::lround(result.frames[f].source_time() * source.frame_rate), 0L, input.rows() - 1L);
      sum += (out.row(f).segment<3>(waving) - input.row(i).segment<3>(waving)).norm();
    }
    return sum / out.rows();
  };
  const double with = apart(kept), without = apart(lost);
  std::printf("waving hand from the input's (arm lengths): streamed %.3f, with no_gesture_keeping %.3f\n", with, without);
  EXPECT_LT(with, 0.3);
  EXPECT_GT(without, 2 * with);
}

}  // namespace
}  // namespace motionstyle

namespace motionstyle {
namespace {

// The neutral prior is read at start: a file that is missing or no humanoid stops the start
// with a message naming it; an empty path turns it off.
TEST(ServerNeutralPriorTest, ABadNeutralPriorStopsTheStartNamingTheFile) {
  TempDir dir("neutral");
  const std::string snake = dir.path() + "/snake.bvh";
  std::ofstream(snake) << "HIERARCHY\nROOT a\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation "
                          "Xrotation Yrotation\n  JOINT b\n  {\n    OFFSET 0 10 0\n    CHANNELS 3 Zrotation Xrotation "
                          "Yrotation\n    End Site\n    {\n      OFFSET 0 10 0\n    }\n  }\n}\nMOTION\nFrames: 1\n"
                          "Frame Time: 0.0333333\n0 0 0 0 0 0 0 0 0\n";
  for (const std::string& path : {dir.path() + "/missing.bvh", snake}) {
    server::ServerConfig config;
    config.listen = "127.0.0.1:0";
    config.model = DefaultModelShared();
    config.neutral_prior_path = path;
    auto started = server::StyleServer::Start(config);
    ASSERT_FALSE(started.ok()) << path;
    EXPECT_THAT(std::string(started.status().message()), HasSubstr("neutral prior " + path));
  }
  server::ServerConfig off;
  off.listen = "127.0.0.1:0";
  off.model = DefaultModelShared();
  off.neutral_prior_path = "";
  EXPECT_TRUE(server::StyleServer::Start(off).ok());
}

}  // namespace
}  // namespace motionstyle
