// The server's Prometheus metrics (prometheus-cpp), served in the text format on an optional
// HTTP port:
//   motionstyle_requests_total{method, code}      RPCs finished, by gRPC status code name
//   motionstyle_active_streams                    Stylize streams open now
//   motionstyle_stylized_frames_total             output frames sent (rate() gives frames/s)
//   motionstyle_frame_latency_seconds             per output frame: from the arrival of the
//                                                 last input frame it depends on to its send
//                                                 (the algorithmic lookahead is not in it)
//   motionstyle_style_cache_{hits,misses}_total   style lookups
//   motionstyle_style_cache_bytes / _styles       what the cache holds
//   motionstyle_idle_streams_ended_total          streams ended by --stream-idle-seconds
//   process_cpu_seconds_total, process_resident_memory_bytes, process_open_fds,
//   process_threads
//                                                 the process itself, read from /proc/self
//                                                 at each scrape (names as other languages'
//                                                 Prometheus clients give them)
#pragma once

#include <cstddef>
#include <memory>
#include <string>

#include "absl/status/statusor.h"

namespace prometheus {
class Collectable;
class Counter;
class Exposer;
class Gauge;
class Histogram;
class Registry;
template <typename T>
class Family;
}  // namespace prometheus

namespace motionstyle::server {

class Metrics {
 public:
  Metrics();
  ~Metrics();
  Metrics(const Metrics&) = delete;
  Metrics& operator=(const Metrics&) = delete;

  // Serves the metrics at http://<address>/metrics ("HOST:PORT"; port 0 picks a free one)
  // and returns the bound port. UNAVAILABLE when the address cannot be bound.
  absl::StatusOr<int> Expose(const std::string& address);

  void CountRequest(const std::string& method, const std::string& code);
  void StreamOpened();
  void StreamClosed();
  void CountFrames(long frames);
  void ObserveFrameLatency(double seconds);
  void CacheHit();
  void CacheMiss();
  void SetCacheBytes(std::size_t bytes, std::size_t styles);
  void IdleStreamEnded();

  // Every metric in the Prometheus text format (what the HTTP port serves).
  std::string Text() const;

 private:
  std::shared_ptr<prometheus::Registry> registry_;
  std::shared_ptr<prometheus::Collectable> process_;
  std::unique_ptr<prometheus::Exposer> exposer_;
  prometheus::Family<prometheus::Counter>* requests_;
  prometheus::Gauge* active_streams_;
  prometheus::Counter* frames_;
  prometheus::Histogram* latency_;
  prometheus::Counter* cache_hits_;
  prometheus::Counter* cache_misses_;
  prometheus::Gauge* cache_bytes_;
  prometheus::Gauge* cache_styles_;
  prometheus::Counter* idle_ended_;
};

}  // namespace motionstyle::server
