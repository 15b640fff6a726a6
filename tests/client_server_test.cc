// motionstyle::Client and the load test against real servers on 127.0.0.1 (ephemeral
// ports), started in-process with motionstyle_service on the synthetic test model, so the
// tests need no motion capture: every RPC through the client, whole-clip streams (paced and
// not, with a transition and in another channel layout), errors with the server's codes,
// the bearer token, and the re-register path against a replica that lacks the style.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <filesystem>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "loadtest.h"
#include "motionstyle/bvh.h"
#include "motionstyle/channel_frames.h"
#include "motionstyle/client.h"
#include "motionstyle/clip.h"
#include "motionstyle/synthetic_motion.h"
#include "server.h"
#include "synthetic_model.h"
#include "test_data.h"

namespace motionstyle {
namespace {

using grpc::health::v1::HealthCheckResponse;

std::shared_ptr<const Model> SharedModel() {
  static const auto model = std::make_shared<const Model>(testing::SyntheticModel());
  return model;
}

std::unique_ptr<server::StyleServer> StartServer(const std::string& token = "") {
  server::ServerConfig config;
  config.listen = "127.0.0.1:0";
  config.model = SharedModel();
  if (!token.empty()) config.service.auth_tokens = {token};
  auto started = server::StyleServer::Start(config);
  EXPECT_TRUE(started.ok()) << started.status();
  return started.ok() ? std::move(*started) : nullptr;
}

Bvh Walk(double cadence, int frames = 240, double turn_rate = 0) {
  SyntheticWalk walk;
  walk.frames = frames;
  walk.cadence = cadence;
  walk.turn_rate = turn_rate;
  auto bvh = BvhFromClip(MakeSyntheticWalk(walk), testing::SyntheticBvhLayout());
  EXPECT_TRUE(bvh.ok()) << bvh.status();
  return *bvh;
}

std::unique_ptr<Client> ConnectTo(const std::string& target, const std::string& token = "") {
  ClientOptions options;
  options.deadline_seconds = 60;
  options.bearer_token = token;
  auto client = Client::Connect(target, options);
  EXPECT_TRUE(client.ok());
  return std::move(*client);
}

class ClientServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    server_a_ = StartServer();
    server_b_ = StartServer();
    ASSERT_TRUE(server_a_ && server_b_);
    a_ = ConnectTo(server_a_->address());
    b_ = ConnectTo(server_b_->address());
  }
  void TearDown() override {
    if (server_a_) server_a_->Shutdown(absl::Seconds(1));
    if (server_b_) server_b_->Shutdown(absl::Seconds(1));
  }
  std::unique_ptr<server::StyleServer> server_a_, server_b_;
  std::unique_ptr<Client> a_, b_;
};

TEST_F(ClientServerTest, ModelInfoAndHealth) {
  auto info = a_->ModelInfo();
  ASSERT_TRUE(info.ok()) << info.status();
  EXPECT_DOUBLE_EQ(info->frame_rate(), 30);
  EXPECT_EQ(info->channels_per_frame(), Walk(1.8, 30).num_channels());
  EXPECT_GT(info->lookahead_frames(), 0);
  EXPECT_LE(info->low_latency_lookahead_frames(), info->lookahead_frames());
  auto health = a_->Health();
  ASSERT_TRUE(health.ok()) << health.status();
  EXPECT_EQ(*health, HealthCheckResponse::SERVING);
}

// A client next to its engine can reach the server over a Unix domain socket, as gRPC's
// "unix:PATH" targets do; the server reports that address as given, not "unix:<port>".
TEST(ClientUnixSocket, ServesAndReportsTheSocketsAddress) {
  const std::filesystem::path socket =
      std::filesystem::temp_directory_path() / ("motionstyle-test-" + std::to_string(::getpid()) + ".sock");
  std::filesystem::remove(socket);
  server::ServerConfig config;
  config.listen = "unix:" + socket.string();
  config.model = SharedModel();
  auto started = server::StyleServer::Start(config);
  ASSERT_TRUE(started.ok()) << started.status();
  EXPECT_EQ((*started)->address(), config.listen);
  auto info = ConnectTo((*started)->address())->ModelInfo();
  ASSERT_TRUE(info.ok()) << info.status();
  EXPECT_DOUBLE_EQ(info->frame_rate(), 30);
  // A second server on the path of a running one is refused (gRPC would unlink the first's
  // socket and take the path over); the first keeps serving.
  auto second = server::StyleServer::Start(config);
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(std::string(second.status().message()), ::testing::HasSubstr("another process is listening"));
  EXPECT_TRUE(ConnectTo((*started)->address())->ModelInfo().ok());
  (*started)->Shutdown(absl::Seconds(1));
  started->reset();
  std::filesystem::remove(socket);
}

// The socket file a crashed server leaves behind (nothing listening on it) does not stop the
// next one.
TEST(ClientUnixSocket, AStaleSocketFileIsReplaced) {
  const std::filesystem::path socket =
      std::filesystem::temp_directory_path() / ("motionstyle-stale-" + std::to_string(::getpid()) + ".sock");
  std::filesystem::remove(socket);
  {  // a socket bound to the path and closed without removing it, as a killed process leaves it
    const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
    ASSERT_GE(fd, 0);
    sockaddr_un address{};
    address.sun_family = AF_UNIX;
    std::snprintf(address.sun_path, sizeof(address.sun_path), "%s", socket.c_str());
    ASSERT_EQ(::bind(fd, reinterpret_cast<const sockaddr*>(&address), sizeof(address)), 0) << std::strerror(errno);
    ::close(fd);
  }
  ASSERT_TRUE(std::filesystem::is_socket(socket));
  server::ServerConfig config;
  config.listen = "unix:" + socket.string();
  config.model = SharedModel();
  auto started = server::StyleServer::Start(config);
  ASSERT_TRUE(started.ok()) << started.status();
  EXPECT_TRUE(ConnectTo((*started)->address())->ModelInfo().ok());
  (*started)->Shutdown(absl::Seconds(1));
  started->reset();
  std::filesystem::remove(socket);
}

TEST_F(ClientServerTest, RegisterListGetDelete) {
  const std::string text = FormatBvh(Walk(2.2));
  auto style = a_->RegisterStyleText(text, "brisk");
  ASSERT_TRUE(style.ok()) << style.status();
  EXPECT_EQ(style->style_id().rfind("sty_", 0), 0u) << style->style_id();
  EXPECT_EQ(style->name(), "brisk");
  auto again = a_->RegisterStyleText(text, "brisk");
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->style_id(), style->style_id());  // content-addressed

  auto list = a_->ListStyles();
  ASSERT_TRUE(list.ok()) << list.status();
  ASSERT_EQ(list->size(), 1u);
  EXPECT_EQ((*list)[0].style_id(), style->style_id());
  auto got = a_->GetStyle(style->style_id());
  ASSERT_TRUE(got.ok()) << got.status();
  EXPECT_EQ(got->frames(), style->frames());

  auto deleted = a_->DeleteStyle(style->style_id());
  ASSERT_TRUE(deleted.ok()) << deleted.status();
  EXPECT_TRUE(*deleted);
  // Deleted on purpose: the client forgot it, so no re-registration hides the deletion.
  auto gone = a_->GetStyle(style->style_id());
  ASSERT_FALSE(gone.ok());
  EXPECT_EQ(gone.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(gone.status().message().find(style->style_id()), std::string::npos) << gone.status();
  auto deleted_twice = a_->DeleteStyle(style->style_id());
  ASSERT_TRUE(deleted_twice.ok());
  EXPECT_FALSE(*deleted_twice);
}

TEST_F(ClientServerTest, RegisterFileAndResolve) {
  const std::string path = (std::filesystem::temp_directory_path() / "client_server_test_style.bvh").string();
  ASSERT_TRUE(WriteBvhFile(Walk(2.0), path).ok());
  auto id = a_->ResolveStyle(path);
  ASSERT_TRUE(id.ok()) << id.status();
  auto info = a_->GetStyle(*id);
  ASSERT_TRUE(info.ok());
  EXPECT_EQ(info->name(), "client_server_test_style");  // the file's stem
  EXPECT_EQ(*a_->ResolveStyle(*id), *id);               // an id stays an id
  auto bad = a_->RegisterStyleText("HIERARCHY\nROOT x\n", "broken");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument) << bad.status();
  std::filesystem::remove(path);
}

TEST_F(ClientServerTest, StylizeClipReturnsTheWholeClipInTheInputLayout) {
  auto style = a_->RegisterStyleText(FormatBvh(Walk(2.3)), "fast");
  ASSERT_TRUE(style.ok()) << style.status();
  const Bvh source = Walk(1.5, 300);
  auto result = a_->StylizeClip({{style->style_id(), 1}}, source);
  ASSERT_TRUE(result.ok()) << result.status();
  const int n = result->output.num_frames();
  EXPECT_GT(n, 200);
  EXPECT_EQ(result->output.num_channels(), source.num_channels());
  EXPECT_TRUE(result->output.motion.allFinite());
  ASSERT_EQ(result->source_times.size(), static_cast<std::size_t>(n));
  ASSERT_EQ(result->latency_ms.size(), static_cast<std::size_t>(n));
  EXPECT_NEAR(result->source_times.back(), (source.num_frames() - 1) / 30.0, 0.5);
  EXPECT_EQ(result->lookahead_frames, a_->ModelInfo()->lookahead_frames());
  EXPECT_FALSE(result->retried);
  // The output is a valid BVH of the input's hierarchy.
  auto reparsed = ParseBvh(FormatBvh(result->output));
  ASSERT_TRUE(reparsed.ok()) << reparsed.status();
  EXPECT_TRUE(ClipFromBvh(*reparsed).ok());
}

TEST_F(ClientServerTest, StylizeClipRealtimeWithTransitionAndStrength) {
  auto fast = a_->RegisterStyleText(FormatBvh(Walk(2.4)), "fast");
  auto slow = a_->RegisterStyleText(FormatBvh(Walk(1.3)), "slow");
  ASSERT_TRUE(fast.ok() && slow.ok());
  StylizeClipOptions options;
  options.realtime = true;  // 90 frames at 30 frames/s: 3 s
  options.strength = 0.8;
  options.transition_to = slow->style_id();
  options.transition_at = 1;
  options.transition_over = 1;
  auto result = a_->StylizeClip({{fast->style_id(), 1}}, Walk(1.8, 90), options);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_GT(result->output.num_frames(), 45);
  EXPECT_TRUE(result->output.motion.allFinite());
  // Paced: latency beyond the lookahead is processing time, far below a frame period x 10.
  std::vector<double> latency = result->latency_ms;
  std::sort(latency.begin(), latency.end());
  EXPECT_LT(latency[latency.size() / 2], 300) << "median latency beyond the lookahead, ms";
}

// StylizeClipOptions::parts_to: Control.parts sent at its time, the stream opened with parts.
// Before the ramp the output is the lower-body stream's; after it, close to a whole-body one.
TEST_F(ClientServerTest, StylizeClipWithALivePartsRamp) {
  auto fast = a_->RegisterStyleText(FormatBvh(Walk(2.4)), "fast");
  ASSERT_TRUE(fast.ok()) << fast.status();
  const Bvh source = Walk(1.8, 150);
  StylizeClipOptions options;
  options.rigid = true;  // one output frame per input frame: rows compare
  auto run = [&](const std::string& parts, const StylizeClipOptions& o) {
    auto result = a_->StylizeClip({{fast->style_id(), 1, parts}}, source, o);
    EXPECT_TRUE(result.ok()) << result.status();
    return result.ok() ? *std::move(result) : StylizeClipResult{};
  };
  const StylizeClipResult lower = run("lower-body", options);
  const StylizeClipResult whole = run("whole-body", options);
  StylizeClipOptions ramp = options;
  ramp.parts_to = {"whole-body"};
  ramp.parts_at = 2.5;
  ramp.parts_over = 1;
  const StylizeClipResult ramped = run("lower-body", ramp);
  const int n = ramped.output.num_frames();
  ASSERT_GT(n, 120);
  ASSERT_EQ(lower.output.num_frames(), n);
  ASSERT_EQ(whole.output.num_frames(), n);
  auto row_distance = [&](const Bvh& a, const Bvh& b, int f) { return (a.motion.row(f) - b.motion.row(f)).norm(); };
  // The ramp reaches back by the stream's lookahead at most (patches overlapping its start).
  const double unchanged_until = ramp.parts_at - ramped.lookahead_frames / 30.0;
  ASSERT_GT(unchanged_until, 0.9);
  int compared = 0;
  for (int f = 0; f < n && ramped.source_times[f] < unchanged_until; ++f, ++compared)
    ASSERT_LT(row_distance(ramped.output, lower.output, f), 1e-9) << "frame " << f << ", before the ramp";
  EXPECT_GT(compared, 20);
  double apart = 0, left = 0;
  for (int f = n - 30; f < n; ++f) {
    apart += row_distance(lower.output, whole.output, f);
    left += row_distance(ramped.output, whole.output, f);
  }
  EXPECT_GT(apart, 1.0) << "the parts must matter for the test to mean anything";
  EXPECT_LT(left, 0.3 * apart) << "after the ramp the stream is near the whole-body one";
  // A stream opened without parts refuses a live change, with the server's reason.
  auto refused = a_->StylizeClip({{fast->style_id(), 1}}, source, [&] {
    StylizeClipOptions o = ramp;
    o.parts_to = {"whole-body", "legs"};  // one part too many
    return o;
  }());
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kInvalidArgument) << refused.status();
}

// A style given as its walk (stepping) and a standing take (standing), through the client
// and a real server. The bundled wave stands throughout and stands in for the style's standing
// take: its legs keep their own motion with the take's posture (its feet planted), while the
// chest and everything above it are the standing take's output alone.
TEST_F(ClientServerTest, AStanceGivesAStandingSourceTheStandingTake) {
  const std::string walk = testing::ExamplePath("dataset-2_walk_active_001.bvh"),
                    stand = testing::ExamplePath("dataset-1_bye_active_001.bvh");
  auto source = ReadBvhFile(stand);
  ASSERT_TRUE(source.ok()) << source.status();
  auto run = [&](const std::vector<StyleRef>& styles) {
    auto result = a_->StylizeClip(styles, *source);
    EXPECT_TRUE(result.ok()) << result.status();
    auto clip = result.ok() ? ClipFromBvh(result->output) : absl::StatusOr<Clip>(absl::UnknownError("no output"));
    EXPECT_TRUE(clip.ok()) << clip.status();
    return clip.ok() ? *std::move(clip) : Clip();
  };
  const Clip pair = run({StyleRef(walk, 1, "", Stance::kStepping), StyleRef(stand, 1, "", Stance::kStanding)});
  const Clip take = run({StyleRef(stand)});
  const Clip walk_only = run({StyleRef(walk)});
  ASSERT_EQ(pair.num_frames, take.num_frames);
  ASSERT_EQ(pair.num_frames, walk_only.num_frames);
  auto apart = [&](const Clip& a, const Clip& b, const std::string& name) {
    const auto& names = a.skeleton.names;
    const int j = static_cast<int>(std::find(names.begin(), names.end(), name) - names.begin());
    EXPECT_LT(j, a.num_joints()) << name;
    double worst = 0;
    for (int f = 0; f < a.num_frames && j < a.num_joints(); ++f)
      worst = std::max(worst, a.rotation(f, j).angularDistance(b.rotation(f, j)));
    return worst;
  };
  std::printf("standing wave through the server: the pair's chest %.2g rad from the standing take's, its thigh %.2g; "
              "its thigh %.2g from the walk alone's\n", apart(pair, take, "Chest"), apart(pair, take, "UpperLeg_L"),
              apart(pair, walk_only, "UpperLeg_L"));
  for (const char* joint : {"Chest", "Neck", "Head", "Hand_R"}) EXPECT_LT(apart(pair, take, joint), 1e-4) << joint;
  EXPECT_GT(apart(pair, take, "UpperLeg_L"), 0.01);
  EXPECT_GT(apart(pair, walk_only, "UpperLeg_L"), 0.1);
}

TEST_F(ClientServerTest, BlendAndOtherChannelLayout) {
  auto fast = a_->RegisterStyleText(FormatBvh(Walk(2.4)), "fast");
  auto slow = a_->RegisterStyleText(FormatBvh(Walk(1.3)), "slow");
  ASSERT_TRUE(fast.ok() && slow.ok());
  // The same walk with XYZ rotation channels instead of ZXY: sent with its input_skeleton.
  Bvh layout = testing::SyntheticBvhLayout();
  for (BvhJoint& joint : layout.joints) {
    for (Channel& c : joint.channels) {
      if (c == Channel::kZrotation) c = Channel::kXrotation;
      else if (c == Channel::kXrotation) c = Channel::kYrotation;
      else if (c == Channel::kYrotation) c = Channel::kZrotation;
    }
  }
  SyntheticWalk walk;
  walk.frames = 200;
  auto source = BvhFromClip(MakeSyntheticWalk(walk), layout);
  ASSERT_TRUE(source.ok()) << source.status();
  auto result = a_->StylizeClip({{fast->style_id(), 0.7}, {slow->style_id(), 0.3}}, *source);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_GT(result->output.num_frames(), 100);
  EXPECT_EQ(result->output.joints[1].channels, source->joints[1].channels);
  EXPECT_TRUE(result->output.motion.allFinite());
}

// A synthetic walk as a Mixamo export would name it, Z up, in metres, at 60 frames/s: a rig
// the model was not trained on, passed through the client unchanged.
Bvh MixamoZUpMetres(double cadence, int frames) {
  static const std::map<std::string, std::string> kMixamo = {
      {"Hips", "Hips"}, {"Spine", "Spine"}, {"Chest", "Spine2"}, {"Neck", "Neck"}, {"Head", "Head"},
      {"Shoulder_L", "LeftArm"}, {"Elbow_L", "LeftForeArm"}, {"Hand_L", "LeftHand"},
      {"Shoulder_R", "RightArm"}, {"Elbow_R", "RightForeArm"}, {"Hand_R", "RightHand"},
      {"UpperLeg_L", "LeftUpLeg"}, {"LowerLeg_L", "LeftLeg"}, {"Foot_L", "LeftFoot"},
      {"UpperLeg_R", "RightUpLeg"}, {"LowerLeg_R", "RightLeg"}, {"Foot_R", "RightFoot"}};
  SyntheticWalk walk;
  walk.frames = frames;
  walk.cadence = cadence;
  walk.frame_rate = 60;
  Clip clip = MakeSyntheticWalk(walk);
  const Quat r = Quat::FromTwoVectors(Vec3::UnitY(), Vec3::UnitZ());
  for (std::string& name : clip.skeleton.names) name = "mixamorig:" + kMixamo.at(name);
  for (auto& o : clip.skeleton.offsets) o = 0.01 * (r * o);
  for (auto& e : clip.skeleton.end_sites) e = 0.01 * (r * e);
  for (auto& t : clip.translations) t = 0.01 * (r * t);
  for (auto& q : clip.rotations) q = r * q * r.conjugate();
  Bvh layout = testing::SyntheticBvhLayout();
  for (std::size_t j = 0; j < layout.joints.size(); ++j) layout.joints[j].name = clip.skeleton.names[j];
  auto bvh = BvhFromClip(clip, layout);
  EXPECT_TRUE(bvh.ok()) << bvh.status();
  bvh->frame_time = 1.0 / 60;
  return *bvh;
}

// Frames in quaternions (FrameFormat) give the BVH channel frames' output: the server
// converts no Euler angles, the client does, and the motion is the same to rounding.
TEST_F(ClientServerTest, QuaternionFramesGiveTheSameOutput) {
  auto style = a_->RegisterStyleText(FormatBvh(Walk(2.3)), "fast");
  ASSERT_TRUE(style.ok()) << style.status();
  for (const Bvh& source : {Walk(1.5, 150), MixamoZUpMetres(1.6, 300)}) {
    auto channels = a_->StylizeClip({{style->style_id(), 1}}, source);
    ASSERT_TRUE(channels.ok()) << channels.status();
    StylizeClipOptions options;
    options.frame_format = FrameFormat::kQuaternions;
    auto quaternions = a_->StylizeClip({{style->style_id(), 1}}, source, options);
    ASSERT_TRUE(quaternions.ok()) << quaternions.status();
    ASSERT_EQ(quaternions->output.num_frames(), channels->output.num_frames());
    EXPECT_EQ(quaternions->output.joints.size(), source.joints.size());
    EXPECT_EQ(quaternions->source_times, channels->source_times);
    const Clip a = *ClipFromBvh(channels->output), b = *ClipFromBvh(quaternions->output);
    double rotation = 0, translation = 0;
    for (std::size_t i = 0; i < a.rotations.size(); ++i) {
      rotation = std::max(rotation, a.rotations[i].angularDistance(b.rotations[i]));
      translation = std::max(translation, (a.translations[i] - b.translations[i]).norm());
    }
    EXPECT_LT(rotation, 1e-6) << source.joints[0].name;
    EXPECT_LT(translation, 1e-6) << source.joints[0].name;
  }
}

TEST_F(ClientServerTest, StylizeClipOnAnotherRigComesBackOnThatRig) {
  // The style on another rig too (Z up, metres), registered as a file would be.
  auto fast = a_->RegisterStyleText(FormatBvh(MixamoZUpMetres(2.4, 480)), "fast-mixamo");
  ASSERT_TRUE(fast.ok()) << fast.status();
  const Bvh source = MixamoZUpMetres(1.6, 400);
  auto result = a_->StylizeClip({{fast->style_id(), 1}}, source);
  ASSERT_TRUE(result.ok()) << result.status();
  const Bvh& out = result->output;
  ASSERT_EQ(out.joints.size(), source.joints.size());
  for (std::size_t j = 0; j < out.joints.size(); ++j) {
    EXPECT_EQ(out.joints[j].name, source.joints[j].name);
    EXPECT_EQ(out.joints[j].channels, source.joints[j].channels);
    EXPECT_EQ(out.joints[j].offset, source.joints[j].offset);
  }
  EXPECT_DOUBLE_EQ(out.frame_time, source.frame_time);
  ASSERT_GT(out.num_frames(), 200);
  auto clip = ClipFromBvh(out);
  ASSERT_TRUE(clip.ok()) << clip.status();
  EXPECT_TRUE(out.motion.allFinite());
  // Still Z up and in metres: the pelvis stays about 0.95 m above the floor along Z, and
  // ends where the source's path does (along -Y, the synthetic walk's +Z turned up).
  for (int f = 0; f < clip->num_frames; f += 20) EXPECT_NEAR(clip->translation(f, 0).z(), 0.95, 0.1) << "frame " << f;
  auto source_clip = ClipFromBvh(source);
  ASSERT_TRUE(source_clip.ok());
  const Vec3 end = clip->translation(clip->num_frames - 1, 0);
  const Vec3 source_end = source_clip->translation(source_clip->num_frames - 1, 0);
  EXPECT_LT(source_end.y(), -5);
  EXPECT_NEAR(end.y(), source_end.y(), 0.3);
  EXPECT_NEAR(end.x(), source_end.x(), 0.3);
}

TEST_F(ClientServerTest, ErrorsCarryTheServersCodeAndMessage) {
  auto unknown = a_->StylizeClip({{"sty_0000000000000000", 1}}, Walk(1.8, 60));
  ASSERT_FALSE(unknown.ok());
  EXPECT_EQ(unknown.status().code(), absl::StatusCode::kNotFound) << unknown.status();
  EXPECT_NE(unknown.status().message().find("sty_0000000000000000"), std::string::npos) << unknown.status();

  auto style = a_->RegisterStyleText(FormatBvh(Walk(2.2)), "s");
  ASSERT_TRUE(style.ok());
  StylizeClipOptions options;
  options.strength = 2;
  auto bad = a_->StylizeClip({{style->style_id(), 1}}, Walk(1.8, 60), options);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument) << bad.status();
}

TEST_F(ClientServerTest, ReRegistersOnAReplicaThatLacksTheStyle) {
  // The client registered the style on B; B then loses it (here: deleted behind the
  // client's back, as a fresh replica or an emptied store would be).
  auto style = b_->RegisterStyleText(FormatBvh(Walk(2.2)), "brisk");
  ASSERT_TRUE(style.ok()) << style.status();
  ASSERT_TRUE(*ConnectTo(server_b_->address())->DeleteStyle(style->style_id()));
  auto result = b_->StylizeClip({{style->style_id(), 1}}, Walk(1.6, 120));
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_TRUE(result->retried);
  EXPECT_GT(result->output.num_frames(), 60);
  EXPECT_TRUE(b_->GetStyle(style->style_id()).ok());  // it is there again

  // GetStyle recovers the same way.
  ASSERT_TRUE(*ConnectTo(server_b_->address())->DeleteStyle(style->style_id()));
  auto info = b_->GetStyle(style->style_id());
  ASSERT_TRUE(info.ok()) << info.status();
  EXPECT_EQ(info->name(), "brisk");

  // A client that never registered it gets the NOT_FOUND.
  auto stranger = ConnectTo(server_a_->address());
  auto missing = stranger->StylizeClip({{style->style_id(), 1}}, Walk(1.6, 60));
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound);
}

TEST_F(ClientServerTest, RoundRobinOverReplicasThatShareNothing) {
  ClientOptions options;
  options.load_balancing_policy = "round_robin";
  options.deadline_seconds = 60;
  const std::string target = "ipv4:" + server_a_->address() + "," + server_b_->address();
  auto client = Client::Connect(target, options);
  ASSERT_TRUE(client.ok());
  auto style = (*client)->RegisterStyleText(FormatBvh(Walk(2.2)), "brisk");  // lands on one replica
  ASSERT_TRUE(style.ok()) << style.status();
  int retried = 0;
  for (int i = 0; i < 4; ++i) {
    auto result = (*client)->StylizeClip({{style->style_id(), 1}}, Walk(1.6, 60));
    ASSERT_TRUE(result.ok()) << result.status();
    retried += result->retried;
  }
  EXPECT_LE(retried, 1);  // the other replica learns the style once
  EXPECT_TRUE(ConnectTo(server_a_->address())->GetStyle(style->style_id()).ok());
  EXPECT_TRUE(ConnectTo(server_b_->address())->GetStyle(style->style_id()).ok());
}

TEST_F(ClientServerTest, StreamApiAndCancel) {
  auto style = a_->RegisterStyleText(FormatBvh(Walk(2.2)), "s");
  ASSERT_TRUE(style.ok());
  const Bvh source = Walk(1.8, 120);
  auto stream = a_->OpenStream();
  v1::StylizeConfig config;
  config.add_styles()->set_style_id(style->style_id());
  ASSERT_TRUE(stream->Start(config));
  v1::StylizeResponse response;
  ASSERT_TRUE(stream->Read(&response));
  EXPECT_TRUE(response.has_started());
  ASSERT_TRUE(stream->Write(source.motion.data(), 60, source.num_channels()));
  ASSERT_TRUE(stream->SetStrength(0.5, 0.5));
  stream->Cancel();
  while (stream->Read(&response)) {
  }
  EXPECT_EQ(stream->Finish().code(), absl::StatusCode::kCancelled);
}

// The callback-API stream: the same output frames as the blocking stream for the same
// input, and the server's status (here NOT_FOUND) through on_done.
TEST_F(ClientServerTest, AsyncStreamGivesTheBlockingStreamsOutputAndStatus) {
  auto style = a_->RegisterStyleText(FormatBvh(Walk(2.2)), "s");
  ASSERT_TRUE(style.ok());
  const Bvh source = Walk(1.8, 150);
  v1::StylizeConfig config;
  config.add_styles()->set_style_id(style->style_id());

  std::vector<double> blocking;
  {
    auto stream = a_->OpenStream();
    ASSERT_TRUE(stream->Start(config));
    for (int f = 0; f < source.num_frames(); f += 10) {
      v1::Frames frames;
      AppendFrames(source, f, std::min(10, source.num_frames() - f), &frames);
      ASSERT_TRUE(stream->Write(frames));
    }
    ASSERT_TRUE(stream->WritesDone());
    v1::StylizeResponse response;
    while (stream->Read(&response))
      for (const v1::OutputFrame& frame : response.frames()) blocking.insert(blocking.end(), frame.values().begin(), frame.values().end());
    ASSERT_TRUE(stream->Finish().ok());
  }

  auto run = [&](const v1::StylizeConfig& c, std::vector<double>* values) {
    std::mutex mutex;
    std::condition_variable done_changed;
    std::optional<absl::Status> done;
    bool started = false;
    auto stream = a_->StartAsyncStream(
        c, {[&](const v1::StylizeResponse& r) {
              std::lock_guard<std::mutex> lock(mutex);
              started |= r.has_started();
              for (const v1::OutputFrame& frame : r.frames()) values->insert(values->end(), frame.values().begin(), frame.values().end());
            },
            [&](const absl::Status& status) {
              std::lock_guard<std::mutex> lock(mutex);
              done = status;
              done_changed.notify_all();
            }});
    for (int f = 0; f < source.num_frames(); f += 10) {
      v1::StylizeRequest request;
      AppendFrames(source, f, std::min(10, source.num_frames() - f), request.mutable_frames());
      if (!stream->Write(std::move(request))) break;  // the server ended the stream
    }
    stream->WritesDone();
    std::unique_lock<std::mutex> lock(mutex);
    EXPECT_TRUE(done_changed.wait_for(lock, std::chrono::seconds(30), [&] { return done.has_value(); }));
    EXPECT_EQ(started, done.has_value() && done->ok());
    return done.value_or(absl::DeadlineExceededError("no status"));
  };
  std::vector<double> async;
  const absl::Status ok = run(config, &async);
  EXPECT_TRUE(ok.ok()) << ok;
  EXPECT_EQ(async, blocking);
  EXPECT_FALSE(async.empty());

  v1::StylizeConfig unknown;
  unknown.add_styles()->set_style_id("sty_0000000000000000");
  std::vector<double> none;
  const absl::Status missing = run(unknown, &none);
  EXPECT_EQ(missing.code(), absl::StatusCode::kNotFound) << missing;
  EXPECT_TRUE(none.empty());
}

// The caller may drop the stream and the Client as soon as on_done has been called, while
// the stream has yet to finish with gRPC's objects. A ClientContext holds
// the channel, and a channel's last reference dropped on gRPC's callback thread tears down
// the thread pool that very thread belongs to (an ASan double free inside gRPC). So the
// Client waits, in its destructor, for its streams to have finished with gRPC's objects.
TEST(ClientAsyncStream, DroppingTheClientWaitsForItsStreamsToEnd) {
  auto server = StartServer();
  ASSERT_TRUE(server);
  auto client = ConnectTo(server->address());
  std::promise<void> entered;
  std::atomic<bool> returned{false};
  v1::StylizeConfig unknown;
  unknown.add_styles()->set_style_id("sty_0000000000000000");
  client->StartAsyncStream(unknown, {nullptr, [&](const absl::Status& status) {
                             EXPECT_EQ(status.code(), absl::StatusCode::kNotFound) << status;
                             entered.set_value();
                             // Long enough for the caller to drop everything meanwhile.
                             std::this_thread::sleep_for(std::chrono::milliseconds(300));
                             returned = true;
                           }});
  entered.get_future().wait();
  client.reset();
  EXPECT_TRUE(returned) << "~Client returned while its stream was still in on_done";
  server->Shutdown(absl::Seconds(1));
  server.reset();
  // Nothing else holds gRPC's callback threads now: had ~Client not waited, the stream would
  // let go of the channel about now, on one of them, and ASan would report the double free.
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
}

// A stream still running when its Client goes is cancelled, and its on_done has been
// called when ~Client returns.
TEST(ClientAsyncStream, DroppingTheClientCancelsItsRunningStreams) {
  auto server = StartServer();
  ASSERT_TRUE(server);
  auto client = ConnectTo(server->address());
  auto style = client->RegisterStyleText(FormatBvh(Walk(2.2)), "s");
  ASSERT_TRUE(style.ok()) << style.status();
  v1::StylizeConfig config;
  config.add_styles()->set_style_id(style->style_id());
  std::promise<void> started;
  std::optional<absl::Status> done;
  auto stream = client->StartAsyncStream(config, {[&](const v1::StylizeResponse& r) {
                                                    if (r.has_started()) started.set_value();
                                                  },
                                                  [&](const absl::Status& status) { done = status; }});
  ASSERT_EQ(started.get_future().wait_for(std::chrono::seconds(30)), std::future_status::ready);
  client.reset();  // never half-closed: only the cancel ends it
  ASSERT_TRUE(done.has_value());
  EXPECT_EQ(done->code(), absl::StatusCode::kCancelled) << *done;
  EXPECT_FALSE(stream->Write(v1::StylizeRequest()));
  stream->Cancel();  // harmless once over
  server->Shutdown(absl::Seconds(1));
}

TEST(ClientAuth, BearerToken) {
  auto server = StartServer("s3cret");
  ASSERT_TRUE(server);
  auto anonymous = ConnectTo(server->address())->ModelInfo();
  ASSERT_FALSE(anonymous.ok());
  EXPECT_EQ(anonymous.status().code(), absl::StatusCode::kUnauthenticated) << anonymous.status();
  EXPECT_TRUE(ConnectTo(server->address(), "s3cret")->ModelInfo().ok());
  server->Shutdown(absl::Seconds(1));
}

TEST_F(ClientServerTest, LoadTestReportsThroughputLatencyAndNoErrors) {
  auto style = a_->RegisterStyleText(FormatBvh(Walk(2.2)), "s");
  ASSERT_TRUE(style.ok());
  cli::LoadTestOptions options;
  options.streams = 4;
  options.duration_seconds = 2;
  options.style_ids = {style->style_id()};
  cli::LoadTestReport report = *cli::RunLoadTest(*a_, Walk(1.7, 120), 30, options);
  EXPECT_TRUE(report.errors.empty()) << cli::FormatReport(report);
  EXPECT_GT(report.frames_received, 0);
  EXPECT_GT(report.frames_per_second, 0);
  EXPECT_EQ(report.lookahead_frames, a_->ModelInfo()->lookahead_frames());
  EXPECT_GT(report.latency.count, 0);
  EXPECT_LE(report.latency.p50_ms, report.latency.p99_ms);
  const nlohmann::json j = cli::ReportToJson(report);
  EXPECT_EQ(j["streams"], 4);
  EXPECT_TRUE(j["latency_ms"].contains("p99"));
  std::printf("%s", cli::FormatReport(report).c_str());
  // The same in quaternions: the clip converted once, the server's frames in that format.
  options.config.set_frame_format(v1::FRAME_FORMAT_QUATERNIONS);
  report = *cli::RunLoadTest(*a_, Walk(1.7, 120), 30, options);
  EXPECT_TRUE(report.errors.empty()) << cli::FormatReport(report);
  EXPECT_GT(report.frames_received, 0);
}

// With the server's metrics address, the report has the server's CPU per stylised frame from
// its own counters; a wrong address says why the figure is missing.
TEST(ClientLoadTest, ServerCpuPerFrameComesFromTheServersMetrics) {
  server::ServerConfig config;
  config.listen = "127.0.0.1:0";
  config.model = SharedModel();
  config.metrics_address = "127.0.0.1:0";
  auto started = server::StyleServer::Start(config);
  ASSERT_TRUE(started.ok()) << started.status();
  std::unique_ptr<server::StyleServer> server = *std::move(started);
  auto client = ConnectTo(server->address());
  auto style = client->RegisterStyleText(FormatBvh(Walk(2.2)), "s");
  ASSERT_TRUE(style.ok());
  cli::LoadTestOptions options;
  options.streams = 2;
  options.duration_seconds = 1;
  options.style_ids = {style->style_id()};
  options.server_metrics = "127.0.0.1:" + std::to_string(server->metrics_port());
  cli::LoadTestReport report = *cli::RunLoadTest(*client, Walk(1.7, 120), 30, options);
  ASSERT_TRUE(report.server.has_value()) << report.server_metrics_error;
  EXPECT_GE(report.server->frames, report.frames_received);  // the server counts what it sent
  EXPECT_GT(report.server->cpu_seconds, 0);
  EXPECT_GT(report.server->cpu_us_per_frame, 0);
  EXPECT_THAT(cli::FormatReport(report), ::testing::HasSubstr("us per frame"));
  EXPECT_TRUE(cli::ReportToJson(report)["server"].contains("cpu_us_per_frame"));
  options.server_metrics = "127.0.0.1:1";
  report = *cli::RunLoadTest(*client, Walk(1.7, 120), 30, options);
  EXPECT_FALSE(report.server.has_value());
  EXPECT_THAT(report.server_metrics_error, ::testing::HasSubstr("127.0.0.1:1"));
  server->Shutdown(absl::Seconds(1));
}

}  // namespace
}  // namespace motionstyle
