// motionstyle-client loadtest: N concurrent Stylize streams, each sending one clip in a loop
// for a fixed time, then a report of throughput, per-frame latency and errors.
//
// Latency of an output frame: from sending the input frame whose arrival released it (the
// server names it in OutputFrame.released_by_frame) to receiving it, so the algorithmic
// lookahead is neither hidden nor counted twice; it is reported apart (frames and ms). The
// tail a half-close releases is not timed.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "absl/status/statusor.h"
#include "motionstyle/bvh.h"
#include "motionstyle/client.h"
#include "motionstyle/latency_stats.h"

namespace motionstyle::cli {

struct LoadTestOptions {
  int streams = 1;
  double duration_seconds = 10;
  // Stream i starts at i / streams of this (seconds). Real clients start independently; 64
  // streams started together run in lockstep, every one deciding its patches on the same
  // frame, which is a burst no independent set of clients produces.
  double ramp_seconds = 1;
  // One frame per message at the model's frame rate; otherwise as fast as flow control
  // allows, `frames_per_message` frames per message.
  bool realtime = false;
  int frames_per_message = 8;
  // Not real time: frames a stream may have sent beyond the last one an output frame
  // depended on (0: the lookahead + 4 messages). Keeps the test closed-loop.
  int max_in_flight_frames = 0;
  // Stream i uses style_ids[i % size].
  std::vector<std::string> style_ids;
  v1::StylizeConfig config;          // template: styles are filled in per stream; its frame_format is the wire's
  // The server's --metrics HOST:PORT: its CPU time and stylised frames are read before and
  // after, for the server's CPU per frame apart from the client's (empty: not reported).
  std::string server_metrics;
};

// What the server's own metrics say of the test's time (process_cpu_seconds_total,
// motionstyle_stylized_frames_total, before and after).
struct ServerCost {
  double cpu_seconds = 0;            // the server process's CPU time during the test
  double frames = 0;                 // frames it stylised meanwhile (every client's)
  double cpu_us_per_frame = 0;
  double cores = 0;                  // cpu_seconds / wall time: cores the server kept busy
};

struct LoadTestReport {
  int streams = 0;
  bool realtime = false;
  double duration_seconds = 0;       // wall time from the first stream's start to the last end
  std::int64_t frames_sent = 0;
  std::int64_t frames_received = 0;
  double frames_per_second = 0;      // received, all streams together
  LatencySummary latency;
  int lookahead_frames = 0;
  double lookahead_ms = 0;
  std::int64_t streams_opened = 0;
  std::map<std::string, std::int64_t> errors;  // status code name -> count
  std::optional<ServerCost> server;  // with LoadTestOptions::server_metrics
  std::string server_metrics_error;  // why `server` is missing when it was asked for
};

// `clip` is at the model's frame rate (`frame_rate`) in the layout the config names; its
// frames are converted to the config's frame_format once, before the test (a game holds its
// frames in its own format already). Errors only for a clip that format cannot carry.
absl::StatusOr<LoadTestReport> RunLoadTest(Client& client, const Bvh& clip, double frame_rate,
                                           const LoadTestOptions& options);

std::string FormatReport(const LoadTestReport& report);
nlohmann::json ReportToJson(const LoadTestReport& report);

}  // namespace motionstyle::cli
