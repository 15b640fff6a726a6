#include "loadtest.h"

#include <algorithm>
#include <condition_variable>
#include <cmath>
#include <cstdio>
#include <deque>
#include <mutex>
#include <thread>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "motionstyle/async_stylize_stream.h"
#include "motionstyle/channel_frames.h"
#include "motionstyle/metrics_scrape.h"

namespace motionstyle::cli {
namespace {

// Send times of the frames of one stream session, indexed by the session's frame number.
class SendTimes {
 public:
  void Add(Clock::time_point t, int count) { times_.insert(times_.end(), count, t); }
  // Send time of frame `index`, clamped to the frames sent; false when none was sent.
  bool Get(std::int64_t index, Clock::time_point* t) {
    if (times_.empty()) return false;
    index = std::clamp<std::int64_t>(index, base_, base_ + static_cast<std::int64_t>(times_.size()) - 1);
    *t = times_[index - base_];
    // Output frames move forward in source time; keep a margin for elastic warps.
    const std::int64_t keep_from = index - 4096;
    while (base_ < keep_from) {
      times_.pop_front();
      ++base_;
    }
    return true;
  }

 private:
  std::deque<Clock::time_point> times_;
  std::int64_t base_ = 0;
};

// One of the test's streams: the session open now (a stream that fails is reopened) and what
// all its sessions added up to. gRPC's callback threads and the pacing thread share it.
struct LoadStream {
  std::mutex mutex;
  std::string style_id;
  std::shared_ptr<AsyncStylizeStream> stream;
  // The session.
  Clock::time_point start;
  SendTimes send_times;
  std::int64_t sent = 0;      // frames
  std::int64_t consumed = -1;  // last input frame an output depended on
  int lookahead = -1;
  bool open = false, recovered = false;
  absl::Status status;
  // Totals.
  std::int64_t total_sent = 0, received = 0, opened = 0;
  int last_lookahead = 0;
  std::vector<double> latency_ms;
  std::map<std::string, std::int64_t> errors;
};

// Drives every stream of a load test from one pacing thread over gRPC's callback API, so the
// load generator's own threads are not what the latency measures: in real time each stream
// sends one frame per message at the frame rate; otherwise each stays at most a window of
// frames ahead of the last input frame an output depended on (closed loop), so latency is
// processing, not a queue that the transport's buffers would let grow for seconds.
class LoadTest {
 public:
  // `frames`: the looped clip's `num_frames` frames in the config's format, `per_frame` values each.
  LoadTest(Client& client, std::vector<double> frames, int per_frame, double frame_rate, const LoadTestOptions& options)
      : client_(client),
        frames_(std::move(frames)),
        per_frame_(per_frame),
        num_frames_(static_cast<int>(frames_.size() / per_frame)),
        frame_rate_(frame_rate),
        options_(options),
        streams_(options.streams) {
    for (int i = 0; i < options.streams; ++i)
      streams_[i].style_id = options.style_ids[i % options.style_ids.size()];
  }

  void Run(Clock::time_point end) {
    end_ = end;
    std::vector<Clock::time_point> reopen_at;
    const Clock::time_point start = Clock::now();
    for (std::size_t i = 0; i < streams_.size(); ++i)
      reopen_at.push_back(start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(
                                      options_.ramp_seconds * static_cast<double>(i) / streams_.size())));
    while (Clock::now() < end) {
      Clock::time_point wake = std::min(end, Clock::now() + std::chrono::milliseconds(10));
      for (std::size_t i = 0; i < streams_.size(); ++i) {
        LoadStream& s = streams_[i];
        std::unique_lock<std::mutex> lock(s.mutex);
        if (!s.open && s.stream == nullptr) {
          if (Clock::now() >= reopen_at[i]) {
            lock.unlock();
            Open(s);
          }
          continue;
        }
        if (!s.open) {  // the session ended before the test did
          std::shared_ptr<AsyncStylizeStream> ended = std::move(s.stream);
          const absl::Status status = s.status;
          lock.unlock();
          // A replica that lacks the style: register it there and go on (once per stream).
          if (!s.recovered && client_.RecoverNotFound(status, {s.style_id})) {
            s.recovered = true;
            reopen_at[i] = Clock::now();
          } else {
            reopen_at[i] = Clock::now() + std::chrono::milliseconds(100);  // no hot loop on a failing server
          }
          continue;
        }
        if (options_.realtime && s.stream != nullptr) wake = std::min(wake, SendDue(s));
      }
      std::this_thread::sleep_until(wake);
    }
    for (LoadStream& s : streams_) {
      std::lock_guard<std::mutex> lock(s.mutex);
      if (s.open) s.stream->WritesDone();
    }
    std::unique_lock<std::mutex> lock(done_mutex_);
    done_changed_.wait(lock, [&] { return open_count_ == 0; });
  }

  LoadTestReport Report(double elapsed) {
    LoadTestReport report;
    report.streams = options_.streams;
    report.realtime = options_.realtime;
    report.duration_seconds = elapsed;
    std::vector<double> latency;
    for (LoadStream& t : streams_) {
      report.frames_sent += t.total_sent;
      report.frames_received += t.received;
      report.streams_opened += t.opened;
      report.lookahead_frames = std::max(report.lookahead_frames, t.last_lookahead);
      latency.insert(latency.end(), t.latency_ms.begin(), t.latency_ms.end());
      for (const auto& [code, count] : t.errors) report.errors[code] += count;
    }
    report.frames_per_second = elapsed > 0 ? report.frames_received / elapsed : 0;
    report.latency = Summarize(latency);
    report.lookahead_ms = report.lookahead_frames * 1000.0 / frame_rate_;
    return report;
  }

 private:
  void Open(LoadStream& s) {
    v1::StylizeConfig config = options_.config;
    config.clear_styles();
    v1::WeightedStyle* style = config.add_styles();
    style->set_style_id(s.style_id);
    style->set_weight(1);
    {
      std::lock_guard<std::mutex> lock(done_mutex_);
      ++open_count_;
    }
    {
      std::lock_guard<std::mutex> lock(s.mutex);
      s.start = Clock::now();
      s.send_times = SendTimes();
      s.sent = 0;
      s.consumed = -1;
      s.lookahead = -1;
      s.open = true;
      ++s.opened;
    }
    // Not under the stream's lock: gRPC may run a callback (which takes it) before this
    // returns. Until the pointer is stored the callbacks only record.
    std::shared_ptr<AsyncStylizeStream> stream = client_.StartAsyncStream(
        config, {[this, &s](const v1::StylizeResponse& r) { OnResponse(s, r); },
                 [this, &s](const absl::Status& status) { OnDone(s, status); }});
    std::lock_guard<std::mutex> lock(s.mutex);
    s.stream = std::move(stream);
    FillWindow(s);  // when the Started message came first
  }

  // Real time: sends the frames that are due; returns when the next one is.
  Clock::time_point SendDue(LoadStream& s) {
    while (true) {
      const Clock::time_point due =
          s.start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s.sent / frame_rate_));
      if (due >= end_) return end_;
      if (due > Clock::now()) return due;
      if (!Send(s, 1)) return end_;
    }
  }

  // Sends the next `count` frames of the looped clip (lock held).
  bool Send(LoadStream& s, int count) {
    v1::StylizeRequest request;
    v1::Frames* frames = request.mutable_frames();
    frames->set_count(count);
    for (int k = 0; k < count; ++k) {
      const double* row = frames_.data() + static_cast<std::size_t>((s.sent + k) % num_frames_) * per_frame_;
      frames->mutable_values()->Add(row, row + per_frame_);
    }
    s.send_times.Add(Clock::now(), count);
    if (!s.stream->Write(std::move(request))) return false;
    s.sent += count;
    s.total_sent += count;
    return true;
  }

  // Closed loop (not real time): sends while the stream is within its window (lock held).
  void FillWindow(LoadStream& s) {
    if (options_.realtime || s.lookahead < 0 || s.stream == nullptr || !s.open) return;
    if (Clock::now() >= end_) {
      s.stream->WritesDone();
      return;
    }
    const int batch = std::max(1, options_.frames_per_message);
    const std::int64_t window =
        options_.max_in_flight_frames > 0 ? options_.max_in_flight_frames : s.lookahead + 4 * batch;
    while (s.sent - 1 - s.consumed <= window)
      if (!Send(s, batch)) return;
  }

  void OnResponse(LoadStream& s, const v1::StylizeResponse& response) {
    const Clock::time_point now = Clock::now();
    std::lock_guard<std::mutex> lock(s.mutex);
    if (response.has_started()) {
      s.lookahead = response.started().lookahead_frames();
      s.last_lookahead = s.lookahead;
    }
    for (const v1::OutputFrame& frame : response.frames()) {
      // The input frame whose arrival released this output (the server says which). The
      // tail a half-close releases is not a live frame's latency and is not timed.
      const std::int64_t depends = frame.released_by_frame();
      Clock::time_point t;
      if (depends >= 0 && s.send_times.Get(depends, &t))
        s.latency_ms.push_back(std::chrono::duration<double, std::milli>(now - t).count());
      s.consumed = std::max(s.consumed, depends);
      ++s.received;
    }
    FillWindow(s);
  }

  void OnDone(LoadStream& s, const absl::Status& status) {
    {
      std::lock_guard<std::mutex> lock(s.mutex);
      s.open = false;
      s.status = status;
      if (!status.ok()) ++s.errors[absl::StatusCodeToString(status.code())];
    }
    std::lock_guard<std::mutex> lock(done_mutex_);
    --open_count_;
    done_changed_.notify_all();
  }

  Client& client_;
  const std::vector<double> frames_;
  const int per_frame_, num_frames_;
  const double frame_rate_;
  const LoadTestOptions& options_;
  std::vector<LoadStream> streams_;
  Clock::time_point end_;
  std::mutex done_mutex_;
  std::condition_variable done_changed_;
  int open_count_ = 0;
};

}  // namespace

absl::StatusOr<LoadTestReport> RunLoadTest(Client& client, const Bvh& clip, double frame_rate,
                                           const LoadTestOptions& options) {
  auto format = FrameFormatFromProto(options.config.frame_format());
  if (!format.ok()) return format.status();
  auto frames = FrameValuesFromBvh(clip, *format);
  if (!frames.ok()) return frames.status();
  // The server's counters before and after: CPU seconds and stylised frames.
  const auto read_server = [&]() -> absl::StatusOr<std::pair<double, double>> {
    auto text = ScrapeMetrics(options.server_metrics);
    if (!text.ok()) return text.status();
    const double cpu = MetricValue(*text, "process_cpu_seconds_total");
    const double frames = MetricValue(*text, "motionstyle_stylized_frames_total");
    if (std::isnan(cpu) || std::isnan(frames))
      return absl::NotFoundError(absl::StrCat("metrics at ", options.server_metrics,
                                              " lack process_cpu_seconds_total or motionstyle_stylized_frames_total"));
    return std::make_pair(cpu, frames);
  };
  absl::StatusOr<std::pair<double, double>> before = absl::NotFoundError("");
  if (!options.server_metrics.empty()) before = read_server();
  const Clock::time_point start = Clock::now();
  const Clock::time_point end =
      start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(options.duration_seconds));
  LoadTest test(client, *std::move(frames), FrameCodec(clip, *format).values_per_frame(), frame_rate, options);
  test.Run(end);
  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  LoadTestReport report = test.Report(elapsed);
  if (!options.server_metrics.empty()) {
    auto after = before.ok() ? read_server() : before;
    if (after.ok()) {
      ServerCost cost;
      cost.cpu_seconds = after->first - before->first;
      cost.frames = after->second - before->second;
      cost.cpu_us_per_frame = cost.frames > 0 ? 1e6 * cost.cpu_seconds / cost.frames : 0;
      cost.cores = elapsed > 0 ? cost.cpu_seconds / elapsed : 0;
      report.server = cost;
    } else {
      report.server_metrics_error = std::string(after.status().message());
    }
  }
  return report;
}

std::string FormatReport(const LoadTestReport& r) {
  std::string errors;
  for (const auto& [code, count] : r.errors) errors += absl::StrFormat("%s%s=%d", errors.empty() ? "" : ",", code, count);
  if (errors.empty()) errors = "none";
  std::string out = absl::StrFormat("%-8s %-9s %8s %11s %10s %8s %8s %8s %8s  %s\n", "streams", "mode", "seconds",
                                    "frames_out", "frames/s", "p50_ms", "p90_ms", "p99_ms", "max_ms", "errors");
  out += absl::StrFormat("%-8d %-9s %8.1f %11d %10.0f %8.2f %8.2f %8.2f %8.2f  %s\n", r.streams,
                         r.realtime ? "realtime" : "fast", r.duration_seconds, r.frames_received,
                         r.frames_per_second, r.latency.p50_ms, r.latency.p90_ms, r.latency.p99_ms, r.latency.max_ms,
                         errors);
  out += absl::StrFormat(
      "latency: from sending the last input frame each output frame depends on; algorithmic lookahead %d frames "
      "(%.0f ms) not included\n",
      r.lookahead_frames, r.lookahead_ms);
  if (r.server)
    out += absl::StrFormat("server: %.1f CPU s for %.0f frames: %.1f us per frame, %.2f cores busy\n",
                           r.server->cpu_seconds, r.server->frames, r.server->cpu_us_per_frame, r.server->cores);
  if (!r.server_metrics_error.empty()) out += "server: not measured: " + r.server_metrics_error + "\n";
  return out;
}

nlohmann::json ReportToJson(const LoadTestReport& r) {
  nlohmann::json errors = nlohmann::json::object();
  for (const auto& [code, count] : r.errors) errors[code] = count;
  return {{"streams", r.streams},
          {"mode", r.realtime ? "realtime" : "fast"},
          {"duration_s", r.duration_seconds},
          {"frames_sent", r.frames_sent},
          {"frames_received", r.frames_received},
          {"frames_per_second", r.frames_per_second},
          {"latency_ms",
           {{"count", r.latency.count},
            {"mean", r.latency.mean_ms},
            {"p50", r.latency.p50_ms},
            {"p90", r.latency.p90_ms},
            {"p99", r.latency.p99_ms},
            {"max", r.latency.max_ms}}},
          {"lookahead_frames", r.lookahead_frames},
          {"lookahead_ms", r.lookahead_ms},
          {"streams_opened", r.streams_opened},
          {"errors", errors},
          {"server", r.server ? nlohmann::json{{"cpu_seconds", r.server->cpu_seconds},
                                               {"frames", r.server->frames},
                                               {"cpu_us_per_frame", r.server->cpu_us_per_frame},
                                               {"cores", r.server->cores}}
                              : nlohmann::json(nullptr)}};
}

}  // namespace motionstyle::cli
