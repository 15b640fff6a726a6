// The real motionstyle-server program SIGKILLed while 32 streams run and styles are being
// registered, then restarted on the same store and port, twice: every registration it
// acknowledged is listed and reads back the same, every style it lists serves a stream (no
// damaged entry is served), the callers saw UNAVAILABLE, and the same Client reconnects,
// unary calls and streams alike (client.h, "Retries").
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "motionstyle/bvh.h"
#include "motionstyle/client.h"
#include "server_fixture.h"
#include "server_process.h"

namespace motionstyle {
namespace {

using testing::DefaultModelShared;
using testing::ServerProcess;
using testing::SwingClip;
using testing::TailOfFile;
using testing::TempDir;

constexpr int kStreams = 32;
constexpr int kRegistrars = 2;

std::string StyleText(const Clip& clip) { return FormatBvh(testing::ToBvh(clip)); }

// Waits up to `seconds` for the server behind `client` to answer its health check.
bool Serving(Client& client, double seconds) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < until) {
    auto health = client.Health();
    if (health.ok() && *health == grpc::health::v1::HealthCheckResponse::SERVING) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return false;
}

double Since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

struct Load {
  std::atomic<bool> stop{false};
  std::atomic<int> clips_done{0};
  std::mutex mu;
  std::map<std::string, v1::StyleInfo> acknowledged;  // style id -> what the server answered
  std::vector<absl::Status> stream_ends, registration_ends;
};

// Streams `source` with `style` again and again until a call fails or `load.stop`.
void StreamUntilStopped(Client& client, const std::string& style, const Bvh& source, Load& load) {
  absl::Status end;
  while (!load.stop) {
    auto result = client.StylizeClip({{style, 1.0}}, source);
    if (!result.ok()) {
      end = result.status();
      break;
    }
    ++load.clips_done;
  }
  std::lock_guard<std::mutex> lock(load.mu);
  load.stream_ends.push_back(end);
}

// Registers new styles (each clip its own, so its own id) until a call fails or `load.stop`.
void RegisterUntilStopped(Client& client, int registrar, int round, Load& load) {
  absl::Status end;
  for (int i = 0; !load.stop; ++i) {
    const double cadence = 1.6 + 0.4 * registrar + 0.003 * i + 0.0001 * round;
    auto info = client.RegisterStyleText(StyleText(SwingClip(*DefaultModelShared(), 60, cadence, 0.5)),
                                         "r" + std::to_string(registrar) + "_" + std::to_string(i));
    if (!info.ok()) {
      end = info.status();
      break;
    }
    std::lock_guard<std::mutex> lock(load.mu);
    load.acknowledged[info->style_id()] = *info;
  }
  std::lock_guard<std::mutex> lock(load.mu);
  load.registration_ends.push_back(end);
}

TEST(ServerCrashTest, KillNineUnderLoadKeepsEveryAcknowledgedStyleAndClientsReconnect) {
  TempDir dir("crash");
  const std::string log = dir.path() + "/server.log";
  const std::vector<std::string> args = {"--store", dir.path() + "/store", "--max-streams", "64"};
  auto started = ServerProcess::Start(args, log);
  ASSERT_TRUE(started.ok()) << started.status();
  std::unique_ptr<ServerProcess> server = *std::move(started);
  const int port = server->port();
  auto connected = Client::Connect(server->address());
  ASSERT_TRUE(connected.ok()) << connected.status();
  Client& client = **connected;
  auto stream_style = client.RegisterStyleText(StyleText(SwingClip(*DefaultModelShared(), 60, 2.4, 0.6)), "streams");
  ASSERT_TRUE(stream_style.ok()) << stream_style.status();
  const std::string source_text = StyleText(SwingClip(*DefaultModelShared(), 90, 1.6, 0.3));
  auto source = ParseBvh(source_text, "source");
  ASSERT_TRUE(source.ok());

  std::map<std::string, v1::StyleInfo> acknowledged = {{stream_style->style_id(), *stream_style}};
  const auto t0 = std::chrono::steady_clock::now();
  for (int round = 0; round < 2; ++round) {
    SCOPED_TRACE("round " + std::to_string(round));
    Load load;
    std::vector<std::thread> threads;
    for (int s = 0; s < kStreams; ++s)
      threads.emplace_back([&] { StreamUntilStopped(client, stream_style->style_id(), *source, load); });
    for (int r = 0; r < kRegistrars; ++r)
      threads.emplace_back([&, r] { RegisterUntilStopped(client, r, round, load); });
    // Under load: every stream has had time to run, styles are being written.
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while ((load.clips_done < kStreams || [&] {
              std::lock_guard<std::mutex> lock(load.mu);
              return load.acknowledged.size() < 4;
            }()) &&
           std::chrono::steady_clock::now() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    std::printf("[%.1f s] kill: %d clips streamed, %zu styles acknowledged\n", Since(t0), load.clips_done.load(),
                load.acknowledged.size());
    server->Kill();
    load.stop = true;
    for (std::thread& t : threads) t.join();
    std::printf("[%.1f s] callers ended\n", Since(t0));
    ASSERT_GE(load.clips_done, kStreams) << TailOfFile(log);
    // Every caller's call ended UNAVAILABLE (the server is gone), none another way.
    for (const absl::Status& end : load.stream_ends)
      EXPECT_TRUE(absl::IsUnavailable(end) || end.ok()) << "a stream ended " << end;
    int unavailable = 0;
    for (const absl::Status& end : load.stream_ends) unavailable += absl::IsUnavailable(end);
    EXPECT_GT(unavailable, kStreams / 2) << "the streams were running when it was killed";
    for (const absl::Status& end : load.registration_ends)
      EXPECT_TRUE(absl::IsUnavailable(end) || end.ok()) << "a registration ended " << end;
    acknowledged.insert(load.acknowledged.begin(), load.acknowledged.end());

    // The same program on the same store and port; the same Client finds it again.
    started = ServerProcess::Start(args, log, port);
    ASSERT_TRUE(started.ok()) << started.status();
    server = *std::move(started);
    std::printf("[%.1f s] restarted\n", Since(t0));
    ASSERT_TRUE(Serving(client, 20)) << "the Client did not reconnect\n" << TailOfFile(log);
    std::printf("[%.1f s] the Client reconnected\n", Since(t0));
    auto again = client.StylizeClip({{stream_style->style_id(), 1.0}}, *source);
    EXPECT_TRUE(again.ok()) << "a new stream on the same Client: " << again.status();
    // A fresh Client reads the store: the first one would register a missing style again
    // from what it remembers (client.h), hiding a loss.
    auto fresh = Client::Connect(server->address());
    ASSERT_TRUE(fresh.ok());
    Client& checker = **fresh;
    for (const auto& [id, info] : acknowledged) {
      auto read = checker.GetStyle(id);
      ASSERT_TRUE(read.ok()) << "acknowledged style " << id << " (" << info.name() << ") is gone: " << read.status();
      EXPECT_EQ(read->frames(), info.frames()) << id;
      EXPECT_DOUBLE_EQ(read->cadence(), info.cadence()) << id;
      EXPECT_EQ(read->name(), info.name()) << id;
    }
    auto listed = checker.ListStyles();
    ASSERT_TRUE(listed.ok()) << listed.status();
    EXPECT_GE(listed->size(), acknowledged.size());
    // Every listed style is whole: it serves a stream.
    for (const v1::StyleInfo& style : *listed) {
      auto result = checker.StylizeClip({{style.style_id(), 1.0}}, *source);
      EXPECT_TRUE(result.ok()) << style.style_id() << ": " << result.status();
    }
  }
  EXPECT_EQ(server->Terminate(), 0) << TailOfFile(log);
}

}  // namespace
}  // namespace motionstyle
