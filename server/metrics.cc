#include "metrics.h"

#include <sys/resource.h>
#include <unistd.h>

#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "prometheus/collectable.h"
#include "prometheus/counter.h"
#include "prometheus/exposer.h"
#include "prometheus/family.h"
#include "prometheus/gauge.h"
#include "prometheus/histogram.h"
#include "prometheus/registry.h"
#include "prometheus/text_serializer.h"

namespace motionstyle::server {
namespace {

// 0.1 ms to 1 s: the budget is a few ms beyond the lookahead, so the fine end matters.
prometheus::Histogram::BucketBoundaries LatencyBuckets() {
  return {0.0001, 0.00025, 0.0005, 0.001, 0.002, 0.003, 0.005, 0.0075, 0.01, 0.02, 0.05, 0.1, 0.25, 0.5, 1};
}

prometheus::MetricFamily ProcessGauge(const char* name, const char* help, double value) {
  prometheus::ClientMetric metric;
  metric.gauge.value = value;
  return {name, help, prometheus::MetricType::Gauge, {metric}};
}

// The process's CPU time, resident memory, open file descriptors and threads, read when
// scraped, so a soak can see them stay flat and a load test the CPU per frame. -1 where they
// cannot be read.
class ProcessCollectable final : public prometheus::Collectable {
 public:
  std::vector<prometheus::MetricFamily> Collect() const override {
    double resident = -1, threads = -1, fds = -1;
    std::ifstream statm("/proc/self/statm");
    long pages_total = 0, pages_resident = 0;
    if (statm >> pages_total >> pages_resident) resident = static_cast<double>(pages_resident) * sysconf(_SC_PAGESIZE);
    std::ifstream status("/proc/self/status");
    for (std::string line; std::getline(status, line);)
      if (line.rfind("Threads:", 0) == 0) threads = std::stod(line.substr(8));
    std::error_code error;
    std::filesystem::directory_iterator fd("/proc/self/fd", error);
    if (!error) {
      fds = 0;
      for (; fd != std::filesystem::directory_iterator(); fd.increment(error)) ++fds;
      fds -= 1;  // the directory being listed
    }
    rusage usage{};
    const double cpu = ::getrusage(RUSAGE_SELF, &usage) != 0
                           ? -1
                           : usage.ru_utime.tv_sec + usage.ru_stime.tv_sec +
                                 1e-6 * static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
    prometheus::MetricFamily cpu_family = ProcessGauge("process_cpu_seconds_total",
                                                       "User and system CPU time of the server process in seconds", cpu);
    cpu_family.type = prometheus::MetricType::Counter;
    cpu_family.metric[0].counter.value = cpu;
    return {std::move(cpu_family),
            ProcessGauge("process_resident_memory_bytes", "Resident memory of the server process in bytes", resident),
            ProcessGauge("process_open_fds", "Open file descriptors of the server process", fds),
            ProcessGauge("process_threads", "Threads of the server process", threads)};
  }
};

}  // namespace

Metrics::Metrics()
    : registry_(std::make_shared<prometheus::Registry>()), process_(std::make_shared<ProcessCollectable>()) {
  requests_ = &prometheus::BuildCounter()
                   .Name("motionstyle_requests_total")
                   .Help("RPCs finished, by method and gRPC status code")
                   .Register(*registry_);
  active_streams_ = &prometheus::BuildGauge()
                         .Name("motionstyle_active_streams")
                         .Help("Stylize streams open now")
                         .Register(*registry_)
                         .Add({});
  frames_ = &prometheus::BuildCounter()
                 .Name("motionstyle_stylized_frames_total")
                 .Help("Stylised output frames sent")
                 .Register(*registry_)
                 .Add({});
  latency_ = &prometheus::BuildHistogram()
                  .Name("motionstyle_frame_latency_seconds")
                  .Help("Per output frame: from the arrival of the last input frame it depends on to its send")
                  .Register(*registry_)
                  .Add({}, LatencyBuckets());
  cache_hits_ = &prometheus::BuildCounter()
                     .Name("motionstyle_style_cache_hits_total")
                     .Help("Style lookups answered from memory")
                     .Register(*registry_)
                     .Add({});
  cache_misses_ = &prometheus::BuildCounter()
                       .Name("motionstyle_style_cache_misses_total")
                       .Help("Style lookups not in memory (loaded from the store, or unknown)")
                       .Register(*registry_)
                       .Add({});
  idle_ended_ = &prometheus::BuildCounter()
                     .Name("motionstyle_idle_streams_ended_total")
                     .Help("Stylize streams ended because they waited on their client longer than --stream-idle-seconds")
                     .Register(*registry_)
                     .Add({});
  cache_bytes_ = &prometheus::BuildGauge()
                      .Name("motionstyle_style_cache_bytes")
                      .Help("Bytes of style banks in the memory cache")
                      .Register(*registry_)
                      .Add({});
  cache_styles_ = &prometheus::BuildGauge()
                       .Name("motionstyle_style_cache_styles")
                       .Help("Style banks in the memory cache")
                       .Register(*registry_)
                       .Add({});
}

Metrics::~Metrics() = default;

absl::StatusOr<int> Metrics::Expose(const std::string& address) {
  try {
    exposer_ = std::make_unique<prometheus::Exposer>(address);
  } catch (const std::exception& e) {
    return absl::UnavailableError(absl::StrCat("cannot serve metrics on ", address, ": ", e.what()));
  }
  exposer_->RegisterCollectable(registry_);
  exposer_->RegisterCollectable(process_);
  const std::vector<int> ports = exposer_->GetListeningPorts();
  return ports.empty() ? 0 : ports.front();
}

void Metrics::CountRequest(const std::string& method, const std::string& code) {
  requests_->Add({{"method", method}, {"code", code}}).Increment();
}
void Metrics::StreamOpened() { active_streams_->Increment(); }
void Metrics::StreamClosed() { active_streams_->Decrement(); }
void Metrics::CountFrames(long frames) { frames_->Increment(static_cast<double>(frames)); }
void Metrics::ObserveFrameLatency(double seconds) { latency_->Observe(seconds); }
void Metrics::CacheHit() { cache_hits_->Increment(); }
void Metrics::CacheMiss() { cache_misses_->Increment(); }
void Metrics::IdleStreamEnded() { idle_ended_->Increment(); }
void Metrics::SetCacheBytes(std::size_t bytes, std::size_t styles) {
  cache_bytes_->Set(static_cast<double>(bytes));
  cache_styles_->Set(static_cast<double>(styles));
}

std::string Metrics::Text() const {
  std::vector<prometheus::MetricFamily> families = registry_->Collect();
  for (prometheus::MetricFamily& family : process_->Collect()) families.push_back(std::move(family));
  return prometheus::TextSerializer().Serialize(families);
}

}  // namespace motionstyle::server
