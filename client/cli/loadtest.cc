#include "loadtest.h"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cmath>
#include <cstdio>
#include <deque>
#include <mutex>
#include <thread>

#include "absl/status/status.h"
#include "absl/strings/str_format.h"

namespace motionstyle::cli {
namespace {

struct StreamTally {
  std::int64_t sent = 0, received = 0, opened = 0;
  int lookahead = 0;
  std::vector<double> latency_ms;
  std::map<std::string, std::int64_t> errors;
};

// Send times of the frames of one stream, indexed by the stream's frame number.
class SendTimes {
 public:
  void Add(Clock::time_point t, int count) {
    std::lock_guard<std::mutex> lock(mutex_);
    times_.insert(times_.end(), count, t);
  }
  // Send time of frame `index`, clamped to the frames sent; false when none was sent.
  bool Get(std::int64_t index, Clock::time_point* t) {
    std::lock_guard<std::mutex> lock(mutex_);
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
  std::mutex mutex_;
  std::deque<Clock::time_point> times_;
  std::int64_t base_ = 0;
};

void RunStream(Client& client, const Bvh& clip, double frame_rate, const LoadTestOptions& options, int which,
               Clock::time_point end, StreamTally* tally) {
  v1::StylizeConfig config = options.config;
  config.clear_styles();
  const std::string& style_id = options.style_ids[which % options.style_ids.size()];
  v1::WeightedStyle* style = config.add_styles();
  style->set_style_id(style_id);
  style->set_weight(1);
  const int channels = clip.num_channels();
  const int n = clip.num_frames();
  bool recovered = false;

  while (Clock::now() < end) {
    std::unique_ptr<StylizeStream> stream = client.OpenStream();
    ++tally->opened;
    SendTimes send_times;
    std::atomic<int> lookahead{-1};
    std::int64_t sent = 0;
    // Closed loop when not real time: the writer stays at most `window` frames ahead of the
    // last input frame an output depended on, so latency is processing, not a queue that
    // the transport's buffers would let grow for seconds.
    std::mutex progress_mutex;
    std::condition_variable progress_changed;
    std::int64_t consumed = -1;
    bool reader_done = false;
    std::thread writer([&] {
      if (!stream->Start(config)) return;
      const int batch = options.realtime ? 1 : std::max(1, options.frames_per_message);
      std::vector<double> buffer(static_cast<std::size_t>(batch) * channels);
      const Clock::time_point start = Clock::now();
      while (true) {
        if (options.realtime) {
          const auto due = start + std::chrono::duration_cast<Clock::duration>(
                                       std::chrono::duration<double>(sent / frame_rate));
          if (due >= end) break;
          std::this_thread::sleep_until(due);
        } else {
          std::unique_lock<std::mutex> lock(progress_mutex);
          const auto ready = [&] {
            if (reader_done) return true;
            if (lookahead.load() < 0) return false;
            const std::int64_t window = options.max_in_flight_frames > 0 ? options.max_in_flight_frames
                                                                       : lookahead.load() + 4 * batch;
            return sent - 1 - consumed <= window;
          };
          progress_changed.wait_until(lock, end, ready);
          if (reader_done || Clock::now() >= end) break;
        }
        for (int k = 0; k < batch; ++k) {
          const double* row = clip.motion.data() + static_cast<std::size_t>((sent + k) % n) * channels;
          std::copy(row, row + channels, buffer.data() + static_cast<std::size_t>(k) * channels);
        }
        send_times.Add(Clock::now(), batch);
        if (!stream->Write(buffer.data(), batch, channels)) return;
        sent += batch;
      }
      stream->WritesDone();
    });
    v1::StylizeResponse response;
    while (stream->Read(&response)) {
      const Clock::time_point now = Clock::now();
      if (response.has_started()) lookahead = response.started().lookahead_frames();
      std::int64_t last_depends = -1;
      for (const v1::OutputFrame& frame : response.frames()) {
        // The input frame whose arrival released this output (the server says which). The
        // tail a half-close releases is not a live frame's latency and is not timed.
        const std::int64_t depends = frame.released_by_frame();
        Clock::time_point t;
        if (depends >= 0 && send_times.Get(depends, &t)) {
          tally->latency_ms.push_back(std::chrono::duration<double, std::milli>(now - t).count());
        }
        last_depends = std::max(last_depends, depends);
        ++tally->received;
      }
      {
        std::lock_guard<std::mutex> lock(progress_mutex);
        consumed = std::max(consumed, last_depends);
      }
      progress_changed.notify_one();
    }
    {
      std::lock_guard<std::mutex> lock(progress_mutex);
      reader_done = true;
    }
    progress_changed.notify_one();
    writer.join();
    tally->sent += sent;
    if (lookahead >= 0) tally->lookahead = lookahead;
    absl::Status status = stream->Finish();
    if (status.ok()) continue;
    ++tally->errors[absl::StatusCodeToString(status.code())];
    // A replica that lacks the style: register it there and go on (once per stream).
    if (!recovered && client.RecoverNotFound(status, {style_id})) {
      recovered = true;
      continue;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));  // no hot loop on a failing server
  }
}

}  // namespace

LoadTestReport RunLoadTest(Client& client, const Bvh& clip, double frame_rate, const LoadTestOptions& options) {
  std::vector<StreamTally> tallies(options.streams);
  const Clock::time_point start = Clock::now();
  const Clock::time_point end =
      start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(options.duration_seconds));
  std::vector<std::thread> threads;
  for (int i = 0; i < options.streams; ++i) {
    threads.emplace_back(RunStream, std::ref(client), std::cref(clip), frame_rate, std::cref(options), i, end,
                         &tallies[i]);
  }
  for (std::thread& t : threads) t.join();
  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();

  LoadTestReport report;
  report.streams = options.streams;
  report.realtime = options.realtime;
  report.duration_seconds = elapsed;
  std::vector<double> latency;
  for (StreamTally& t : tallies) {
    report.frames_sent += t.sent;
    report.frames_received += t.received;
    report.streams_opened += t.opened;
    report.lookahead_frames = std::max(report.lookahead_frames, t.lookahead);
    latency.insert(latency.end(), t.latency_ms.begin(), t.latency_ms.end());
    for (const auto& [code, count] : t.errors) report.errors[code] += count;
  }
  report.frames_per_second = elapsed > 0 ? report.frames_received / elapsed : 0;
  report.latency = Summarize(latency);
  report.lookahead_ms = report.lookahead_frames * 1000.0 / frame_rate;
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
          {"errors", errors}};
}

}  // namespace motionstyle::cli
