// The client's parts that need no server: argument parsing, latency percentiles, and the
// conversion between BVH files and the protocol's channel values.
#include <gtest/gtest.h>

#include <chrono>

#include <cmath>
#include <vector>

#include "args.h"
#include "motionstyle/bvh.h"
#include "motionstyle/channel_frames.h"
#include "motionstyle/client.h"
#include "motionstyle/latency_stats.h"

namespace motionstyle {
namespace {

constexpr char kTwoJoints[] =
    "HIERARCHY\n"
    "ROOT Hips\n{\n  OFFSET 0 90 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
    "  JOINT Spine\n  {\n    OFFSET 0 10 0\n    CHANNELS 3 Zrotation Yrotation Xrotation\n"
    "    End Site\n    {\n      OFFSET 0 5 0\n    }\n  }\n}\n"
    "MOTION\nFrames: 2\nFrame Time: 0.0333333\n"
    "1 90 2 10 20 30 1 2 3\n"
    "2 91 3 11 21 31 4 5 6\n";

Bvh TwoJoints() {
  auto bvh = ParseBvh(kTwoJoints);
  EXPECT_TRUE(bvh.ok()) << bvh.status();
  return *bvh;
}

TEST(ClientArgs, ParseSecondsAcceptsUnits) {
  EXPECT_DOUBLE_EQ(*cli::ParseSeconds("2"), 2);
  EXPECT_DOUBLE_EQ(*cli::ParseSeconds("1.5s"), 1.5);
  EXPECT_DOUBLE_EQ(*cli::ParseSeconds(" 500ms "), 0.5);
  EXPECT_DOUBLE_EQ(*cli::ParseSeconds("0"), 0);
  for (const char* bad : {"", "s", "-1", "abc", "2x", "nan", "inf", "1.5 s"}) {
    auto r = cli::ParseSeconds(bad);
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  }
}

TEST(ClientArgs, SplitListTrimsAndDropsEmpty) {
  EXPECT_EQ(cli::SplitList("a, b,,c ,"), (std::vector<std::string>{"a", "b", "c"}));
  EXPECT_TRUE(cli::SplitList("").empty());
  EXPECT_EQ(cli::SplitList("sty_0123"), (std::vector<std::string>{"sty_0123"}));
}

TEST(ClientArgs, ParseWeights) {
  EXPECT_EQ(*cli::ParseWeights("0.7,0.3", 2), (std::vector<double>{0.7, 0.3}));
  EXPECT_EQ(*cli::ParseWeights("1, 0, 2"), (std::vector<double>{1, 0, 2}));
  auto count = cli::ParseWeights("0.5,0.3,0.2", 2);
  ASSERT_FALSE(count.ok());
  EXPECT_NE(count.status().message().find("expected 2 weights"), std::string::npos) << count.status();
  EXPECT_NE(count.status().message().find("got 3"), std::string::npos) << count.status();
  EXPECT_FALSE(cli::ParseWeights("0,0").ok());
  EXPECT_FALSE(cli::ParseWeights("-1,2").ok());
  EXPECT_FALSE(cli::ParseWeights("a,b").ok());
  EXPECT_FALSE(cli::ParseWeights("").ok());
}

TEST(ClientArgs, LooksLikeTarget) {
  for (const char* good : {"localhost:50051", "127.0.0.1:0", "[::1]:50051", "dns:///svc.ns:50051", "unix:/tmp/s"}) {
    EXPECT_TRUE(cli::LooksLikeTarget(good)) << good;
  }
  for (const char* bad : {"localhost", ":50051", "host:", "host:port", "host:70000", "::1:50051", "dns:"}) {
    EXPECT_FALSE(cli::LooksLikeTarget(bad)) << bad;
  }
}

TEST(LatencyStats, NearestRankPercentiles) {
  std::vector<double> samples;
  for (int i = 100; i >= 1; --i) samples.push_back(i);  // 1..100, unsorted
  LatencySummary s = Summarize(samples);
  EXPECT_EQ(s.count, 100);
  EXPECT_DOUBLE_EQ(s.p50_ms, 50);
  EXPECT_DOUBLE_EQ(s.p90_ms, 90);
  EXPECT_DOUBLE_EQ(s.p99_ms, 99);
  EXPECT_DOUBLE_EQ(s.max_ms, 100);
  EXPECT_DOUBLE_EQ(s.mean_ms, 50.5);
  EXPECT_DOUBLE_EQ(Percentile(samples, 0), 1);
  EXPECT_DOUBLE_EQ(Percentile(samples, 1), 100);
}

TEST(LatencyStats, SmallAndEmpty) {
  std::vector<double> none;
  LatencySummary e = Summarize(none);
  EXPECT_EQ(e.count, 0);
  EXPECT_EQ(e.p99_ms, 0);
  std::vector<double> one = {3.5};
  LatencySummary s = Summarize(one);
  EXPECT_DOUBLE_EQ(s.p50_ms, 3.5);
  EXPECT_DOUBLE_EQ(s.p99_ms, 3.5);
  std::vector<double> ten = {10, 1, 2, 3, 4, 5, 6, 7, 8, 9};
  s = Summarize(ten);
  EXPECT_DOUBLE_EQ(s.p90_ms, 9);   // rank ceil(0.9 * 10) = 9, not 10 through rounding
  EXPECT_DOUBLE_EQ(s.p99_ms, 10);
}

TEST(ChannelFrames, SkeletonProtoKeepsJointsAndChannelOrder) {
  Bvh bvh = TwoJoints();
  v1::Skeleton skeleton = SkeletonProtoFromBvh(bvh);
  ASSERT_EQ(skeleton.joints_size(), 2);
  EXPECT_EQ(skeleton.joints(0).name(), "Hips");
  EXPECT_EQ(skeleton.joints(0).parent(), -1);
  EXPECT_EQ(skeleton.joints(1).parent(), 0);
  EXPECT_DOUBLE_EQ(skeleton.joints(0).offset(1), 90);
  ASSERT_EQ(skeleton.joints(0).channels_size(), 6);
  EXPECT_EQ(skeleton.joints(0).channels(3), "Zrotation");
  EXPECT_EQ(skeleton.joints(1).channels(0), "Zrotation");
  EXPECT_EQ(skeleton.joints(1).channels(2), "Xrotation");
  EXPECT_TRUE(SameChannelLayout(skeleton, bvh));
}

TEST(ChannelFrames, SameChannelLayoutSeesEveryDifference) {
  Bvh bvh = TwoJoints();
  const v1::Skeleton base = SkeletonProtoFromBvh(bvh);
  v1::Skeleton s = base;
  s.mutable_joints(1)->set_channels(0, "Xrotation");
  s.mutable_joints(1)->set_channels(2, "Zrotation");
  EXPECT_FALSE(SameChannelLayout(s, bvh));  // order
  s = base;
  s.mutable_joints(1)->set_name("Chest");
  EXPECT_FALSE(SameChannelLayout(s, bvh));  // name
  s = base;
  s.mutable_joints(1)->mutable_channels()->RemoveLast();
  EXPECT_FALSE(SameChannelLayout(s, bvh));  // count
  s = base;
  s.add_joints()->set_name("Extra");
  EXPECT_FALSE(SameChannelLayout(s, bvh));  // joints
  s = base;
  s.mutable_joints(0)->set_offset(1, 80);
  EXPECT_TRUE(SameChannelLayout(s, bvh));   // offsets are not part of the layout
}

TEST(ChannelFrames, RoundTripThroughChannelValues) {
  Bvh bvh = TwoJoints();
  v1::Frames frames;
  AppendFrames(bvh, 0, 1, &frames);
  AppendFrames(bvh, 1, 1, &frames);
  EXPECT_EQ(frames.count(), 2);
  ASSERT_EQ(frames.values_size(), 18);
  EXPECT_DOUBLE_EQ(frames.values(9), 2);
  EXPECT_DOUBLE_EQ(frames.values(17), 6);
  std::vector<double> values(frames.values().begin(), frames.values().end());
  auto back = BvhFromChannelValues(bvh, values, 2, bvh.frame_time);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->motion, bvh.motion);
  ASSERT_EQ(back->joints.size(), 2u);
  EXPECT_TRUE(back->joints[1].has_end_site);
  // And through the BVH text, as the CLI writes it.
  auto reparsed = ParseBvh(FormatBvh(*back));
  ASSERT_TRUE(reparsed.ok()) << reparsed.status();
  EXPECT_TRUE(reparsed->motion.isApprox(bvh.motion, 1e-9));
}

TEST(ChannelFrames, WrongValueCountNamesExpectedAndGot) {
  Bvh bvh = TwoJoints();
  auto bad = BvhFromChannelValues(bvh, std::vector<double>(17), 2, 1.0 / 30);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("expected 18"), std::string::npos) << bad.status();
  EXPECT_NE(bad.status().message().find("got 17"), std::string::npos) << bad.status();
  EXPECT_FALSE(BvhFromChannelValues(bvh, std::vector<double>(18), 2, 0).ok());
  auto empty = BvhFromChannelValues(bvh, {}, 0, 1.0 / 30);
  ASSERT_TRUE(empty.ok());
  EXPECT_EQ(empty->num_frames(), 0);
}

TEST(Client, GrpcStatusKeepsCodeAndMessage) {
  absl::Status s = FromGrpcStatus(grpc::Status(grpc::StatusCode::NOT_FOUND, "style sty_00 not found"));
  EXPECT_EQ(s.code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(s.message(), "style sty_00 not found");
  EXPECT_EQ(FromGrpcStatus(grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED, "x")).code(),
            absl::StatusCode::kResourceExhausted);
  EXPECT_TRUE(FromGrpcStatus(grpc::Status::OK).ok());
}

TEST(Client, ConnectFailsOnlyOnLocalProblems) {
  EXPECT_TRUE(Client::Connect("localhost:1").ok());  // lazily connected
  ClientOptions options;
  options.tls_root_cert_file = "/nonexistent/ca.pem";
  auto bad = Client::Connect("localhost:1", options);
  EXPECT_FALSE(bad.ok());
}

// gRPC retries the call (client.h, "Retries") and gives up after its 5 attempts, within
// their 7.5 s of backoff, with UNAVAILABLE: not at the deadline.
TEST(Client, UnreachableServerIsUnavailableOnceTheRetriesAreSpent) {
  ClientOptions options;
  options.deadline_seconds = 30;
  auto client = Client::Connect("127.0.0.1:1", options);
  ASSERT_TRUE(client.ok());
  const auto start = std::chrono::steady_clock::now();
  auto info = (*client)->ModelInfo();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_FALSE(info.ok());
  EXPECT_EQ(info.status().code(), absl::StatusCode::kUnavailable) << info.status();
  EXPECT_LT(seconds, 10);
}

}  // namespace
}  // namespace motionstyle
