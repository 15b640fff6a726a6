// churn_soak: the real motionstyle-server under churn for a while, watched through its
// Prometheus port. Client processes (this program again, --client) open streams that
// finish, streams they cancel mid-way, streams whose deadline passes, streams left idle
// until the server's --stream-idle-seconds ends them, and register, read, list and delete
// styles. Every few seconds the server's resident memory, open file descriptors and threads
// are sampled. It fails (exit 1) when a call ends with a code the churn did not cause, or
// when memory, descriptors or threads grow from the end of the warm-up to the end.
//
//   churn_soak --seconds 600          the recorded run (bench/RESULTS.md)
//   churn_soak --seconds 45           the bounded run ctest does
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "absl/strings/str_cat.h"
#include "motionstyle/bvh.h"
#include "motionstyle/client.h"
#include "motionstyle/metrics_scrape.h"
#include "server_fixture.h"
#include "server_process.h"

namespace motionstyle {
namespace {

using Seconds = std::chrono::duration<double>;

// Seconds since `start`.
double Since(Clock::time_point start) { return Seconds(Clock::now() - start).count(); }

std::string ClipText(const Clip& clip) { return FormatBvh(testing::ToBvh(clip)); }

// ----------------------------------------------------------------------------------------
// A client process: `workers` threads, each doing one action after another until `seconds`.

// What one action ended with, by action and status code name; `expected` holds the codes the
// action causes itself.
struct Tally {
  std::mutex mu;
  std::map<std::string, long> counts;  // "action code" -> calls
  long unexpected = 0;
  void Add(const std::string& action, const absl::Status& status, std::initializer_list<absl::StatusCode> expected) {
    const bool ok = status.ok() || std::find(expected.begin(), expected.end(), status.code()) != expected.end();
    std::lock_guard<std::mutex> lock(mu);
    ++counts[absl::StrCat(action, " ", absl::StatusCodeToString(status.code()))];
    if (!ok) {
      ++unexpected;
      std::fprintf(stderr, "churn_soak client: %s ended %s\n", action.c_str(), status.ToString().c_str());
    }
  }
};

// One Stylize stream written and read on this thread: `frames` frames `per_message` at a
// time, `pause` between messages; a response is read after each message that may release
// one. Returns the stream's status. `cancel_after` > 0: cancels after that many messages.
absl::Status RunStream(Client& client, const std::string& style, const Bvh& source, int per_message, double pause,
                       int cancel_after, double idle_before_frames) {
  std::unique_ptr<StylizeStream> stream = client.OpenStream();
  v1::StylizeConfig config;
  config.add_styles()->set_style_id(style);
  std::thread reader;
  std::atomic<long> received{0};
  if (!stream->Start(config)) return stream->Finish();
  reader = std::thread([&] {
    v1::StylizeResponse response;
    while (stream->Read(&response)) received += response.frames_size();
  });
  if (idle_before_frames > 0) std::this_thread::sleep_for(Seconds(idle_before_frames));  // the server ends it meanwhile
  const int channels = source.num_channels();
  int messages = 0;
  for (int f = 0; f < source.num_frames(); f += per_message) {
    const int count = std::min(per_message, source.num_frames() - f);
    if (!stream->Write(source.motion.row(f).data(), count, channels)) break;
    if (++messages == cancel_after) {
      stream->Cancel();
      break;
    }
    if (pause > 0) std::this_thread::sleep_for(Seconds(pause));
  }
  stream->WritesDone();
  reader.join();
  return stream->Finish();
}

int RunClient(const std::string& address, double seconds, int workers, int seed) {
  auto connected = Client::Connect(address);
  ClientOptions short_deadline;
  short_deadline.deadline_seconds = 0.5;
  auto hurried = Client::Connect(address, short_deadline);
  if (!connected.ok() || !hurried.ok()) return 2;
  Client& client = **connected;
  const Model& model = *testing::DefaultModelShared();
  auto style = client.RegisterStyleText(ClipText(testing::SwingClip(model, 60, 2.4, 0.6)), "soak streams");
  if (!style.ok()) {
    std::fprintf(stderr, "churn_soak client: cannot register: %s\n", style.status().ToString().c_str());
    return 2;
  }
  // Row-major frames in the default layout, as a game sends them.
  auto source = ParseBvh(ClipText(testing::SwingClip(model, 90, 1.6, 0.3)), "source");
  if (!source.ok()) return 2;
  Tally tally;
  std::atomic<long> registered{0};
  const auto start = Clock::now();
  std::vector<std::thread> threads;
  for (int w = 0; w < workers; ++w) {
    threads.emplace_back([&, w] {
      std::mt19937 random(static_cast<unsigned>(seed * 1000 + w));
      std::vector<std::string> mine;  // styles this worker registered and may delete
      while (Since(start) < seconds) {
        const int action = std::uniform_int_distribution<int>(0, 99)(random);
        if (action < 40) {  // a stream that finishes
          tally.Add("stream", RunStream(client, style->style_id(), *source, 8, 0, 0, 0), {});
        } else if (action < 55) {  // cancelled mid-way
          tally.Add("cancel", RunStream(client, style->style_id(), *source, 4, 0.01, 3, 0),
                    {absl::StatusCode::kCancelled});
        } else if (action < 62) {  // its deadline passes (real time: 3 s of frames in 0.5 s)
          tally.Add("deadline", RunStream(**hurried, style->style_id(), *source, 1, 1.0 / 30, 0, 0),
                    {absl::StatusCode::kDeadlineExceeded});
        } else if (action < 66) {  // idle past the server's limit, then frames
          tally.Add("idle", RunStream(client, style->style_id(), *source, 8, 0, 0, 3.0),
                    {absl::StatusCode::kDeadlineExceeded});
        } else if (action < 80 && mine.size() < 4) {  // a new style (at most 4 a worker: the store stays its size)
          const double cadence = 1.5 + 0.0001 * static_cast<double>(registered++) + 0.1 * seed;
          auto info = client.RegisterStyleText(ClipText(testing::SwingClip(model, 60, cadence, 0.5)));
          tally.Add("register", info.status(), {});
          if (info.ok()) mine.push_back(info->style_id());
        } else if (action < 90) {  // a deletion
          if (mine.empty()) continue;
          auto deleted = client.DeleteStyle(mine.front());
          tally.Add("delete", deleted.status(), {});
          if (deleted.ok() && !*deleted) tally.Add("delete", absl::NotFoundError("a style it registered was gone"), {});
          mine.erase(mine.begin());
        } else {  // reads
          tally.Add("list", client.ListStyles().status(), {});
          tally.Add("get", client.GetStyle(style->style_id()).status(), {});
        }
      }
    });
  }
  for (std::thread& t : threads) t.join();
  for (const auto& [what, count] : tally.counts) std::printf("  client %d: %-28s %ld\n", seed, what.c_str(), count);
  std::fflush(stdout);
  return tally.unexpected == 0 ? 0 : 1;
}

// ----------------------------------------------------------------------------------------
// The driver: the server, the client processes, the samples.

struct Sample {
  double t = 0, resident_mb = 0, fds = 0, threads = 0, streams = 0;
};

// NaN figures when the scrape fails: the flatness check then fails.
Sample Take(int metrics_port, double t) {
  const std::string text = ScrapeMetrics(absl::StrCat("127.0.0.1:", metrics_port)).value_or("");
  return {t, MetricValue(text, "process_resident_memory_bytes") / 1e6, MetricValue(text, "process_open_fds"),
          MetricValue(text, "process_threads"), MetricValue(text, "motionstyle_active_streams")};
}

int RunSoak(double seconds, int clients, int workers, double sample_seconds, const std::string& self) {
  testing::TempDir dir("soak");
  const std::string log = dir.path() + "/server.log";
  auto server = testing::ServerProcess::Start({"--store", dir.path() + "/store", "--metrics", "127.0.0.1:0",
                                               "--stream-idle-seconds", "2", "--max-streams", "64"},
                                              log);
  if (!server.ok()) {
    std::fprintf(stderr, "churn_soak: %s\n", server.status().ToString().c_str());
    return 2;
  }
  const int metrics_port = (*server)->metrics_port();
  std::printf("churn_soak: server pid %d on %s, metrics :%d; %d client processes x %d workers for %.0f s\n",
              (*server)->pid(), (*server)->address().c_str(), metrics_port, clients, workers, seconds);
  std::vector<pid_t> children;
  for (int c = 0; c < clients; ++c) {
    const pid_t pid = ::fork();
    if (pid == 0) {
      const std::string a = (*server)->address(), s = absl::StrCat(seconds), w = absl::StrCat(workers),
                        k = absl::StrCat(c);
      ::execl(self.c_str(), self.c_str(), "--client", a.c_str(), "--seconds", s.c_str(), "--workers", w.c_str(),
              "--seed", k.c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
    children.push_back(pid);
  }
  const auto start = Clock::now();
  std::vector<Sample> samples = {Take(metrics_port, 0)};
  std::printf("%8s %12s %8s %8s %8s\n", "t_s", "resident_MB", "fds", "threads", "streams");
  const auto print = [](const Sample& s) {
    std::printf("%8.0f %12.1f %8.0f %8.0f %8.0f\n", s.t, s.resident_mb, s.fds, s.threads, s.streams);
    std::fflush(stdout);
  };
  print(samples.back());
  while (Since(start) < seconds) {
    std::this_thread::sleep_for(Seconds(std::min(sample_seconds, std::max(0.1, seconds - Since(start)))));
    samples.push_back(Take(metrics_port, Since(start)));
    print(samples.back());
  }
  int failed_clients = 0;
  for (pid_t pid : children) {
    int status = 0;
    ::waitpid(pid, &status, 0);
    failed_clients += !(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  }
  // Settled: the clients are gone, their streams ended.
  std::this_thread::sleep_for(Seconds(1));
  samples.push_back(Take(metrics_port, Since(start)));
  print(samples.back());

  // From the end of the warm-up (a fifth of the run, gRPC's pools and the allocator's
  // arenas filled) to the end, nothing may grow beyond noise.
  const Sample* warm = &samples.front();
  for (const Sample& s : samples)
    if (s.t <= seconds / 5) warm = &s;
  const Sample& end = samples.back();
  bool flat = true;
  const auto check = [&](const char* what, double from, double to, double allowed) {
    const bool ok = to - from <= allowed;  // false for NaN: a metric missing is a failure
    std::printf("%-14s %10.1f -> %10.1f (allowed +%.0f) %s\n", what, from, to, allowed, ok ? "flat" : "GREW");
    flat &= ok;
  };
  std::printf("from t=%.0f s to the end:\n", warm->t);
  check("resident MB", warm->resident_mb, end.resident_mb, 32 + 0.1 * warm->resident_mb);
  check("open fds", warm->fds, end.fds, 8);
  check("threads", warm->threads, end.threads, 8);
  check("streams", 0, end.streams, 0);
  if (failed_clients > 0) std::printf("%d client process(es) saw calls end with codes the churn does not cause\n", failed_clients);
  (*server)->Terminate();
  const bool ok = flat && failed_clients == 0;
  if (!ok) std::printf("server log ends:\n%s", testing::TailOfFile(log).c_str());
  std::printf("churn_soak: %s\n", ok ? "PASS" : "FAIL");
  return ok ? 0 : 1;
}

}  // namespace
}  // namespace motionstyle

int main(int argc, char** argv) {
  CLI::App app("churn_soak: motionstyle-server under churn (streams finished, cancelled, timed out, idle; "
               "styles registered and deleted) from client processes; fails when an unexpected error occurs "
               "or memory, open files or threads grow");
  double seconds = 45, sample_seconds = 5;
  int clients = 2, workers = 8, seed = 0;
  std::string client_of;
  app.add_option("--seconds", seconds, "how long the churn runs")->capture_default_str();
  app.add_option("--clients", clients, "client processes")->check(CLI::Range(1, 16))->capture_default_str();
  app.add_option("--workers", workers, "threads per client process, each one call or stream at a time")
      ->check(CLI::Range(1, 64))->capture_default_str();
  app.add_option("--sample-seconds", sample_seconds, "time between samples of the server's metrics")
      ->capture_default_str();
  app.add_option("--client", client_of, "run as one client process of the server at this address (internal)");
  app.add_option("--seed", seed, "the client process's number (internal)");
  CLI11_PARSE(app, argc, argv);
  if (!client_of.empty()) return motionstyle::RunClient(client_of, seconds, workers, seed);
  char self[4096];
  const ssize_t n = ::readlink("/proc/self/exe", self, sizeof self - 1);
  if (n <= 0) return 2;
  self[n] = '\0';
  return motionstyle::RunSoak(seconds, clients, workers, sample_seconds, self);
}
