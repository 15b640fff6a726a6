// motionstyle-server: loads the model, opens the style store and serves
// motionstyle.v1.StyleService (plus grpc.health.v1 and reflection) until SIGTERM or SIGINT,
// then drains running RPCs for --grace-seconds. Every flag can also come from the
// environment variable shown in --help (MOTIONSTYLE_LISTEN, ...), which is how containers
// configure it.
#include <pthread.h>
#include <signal.h>

#include <cstdio>
#include <string>
#include <thread>

#include <CLI/CLI.hpp>

#include "logging.h"
#include "server.h"

namespace {

using motionstyle::server::ServerConfig;

struct Flags {
  ServerConfig config;
  double grace_seconds = 10;
  std::string log_format = "text";
};

void AddFlags(CLI::App& app, Flags& flags) {
  ServerConfig& c = flags.config;
  app.add_option("--listen", c.listen, "gRPC address HOST:PORT (port 0: any free port), or unix:PATH for a Unix domain socket")
      ->envname("MOTIONSTYLE_LISTEN")->capture_default_str();
  app.add_option("--model", c.model_path, "model file")->envname("MOTIONSTYLE_MODEL")->capture_default_str();
  app.add_option("--neutral-prior", c.neutral_prior_path,
                 "BVH of a neutral walk (any humanoid rig) that streams without registered source statistics "
                 "whiten with until their own take over; empty: the first style's statistics")
      ->envname("MOTIONSTYLE_NEUTRAL_PRIOR")->capture_default_str();
  app.add_option("--store", c.store_directory, "style store directory (none: styles in memory only)")
      ->envname("MOTIONSTYLE_STORE");
  app.add_option("--metrics", c.metrics_address, "serve Prometheus metrics on HOST:PORT/metrics (none: off)")
      ->envname("MOTIONSTYLE_METRICS");
  app.add_option("--max-streams", c.service.max_streams, "concurrent Stylize streams (more: RESOURCE_EXHAUSTED)")
      ->envname("MOTIONSTYLE_MAX_STREAMS")->check(CLI::Range(1, 100000))->capture_default_str();
  app.add_option("--cache-bytes", c.cache_bytes, "memory budget of the style cache in bytes (LRU eviction)")
      ->envname("MOTIONSTYLE_CACHE_BYTES")->check(CLI::PositiveNumber)->capture_default_str();
  app.add_option("--stream-idle-seconds", c.service.stream_idle_seconds,
                 "end a Stylize stream that waits this long on its client (no message, or replies not read) "
                 "with DEADLINE_EXCEEDED (0: never)")
      ->envname("MOTIONSTYLE_STREAM_IDLE_SECONDS")->check(CLI::NonNegativeNumber)->capture_default_str();
  app.add_option("--store-bytes", c.store_bytes,
                 "bound on the --store directory's style files in bytes; a registration past it is "
                 "RESOURCE_EXHAUSTED, nothing is evicted from disk (0: no bound)")
      ->envname("MOTIONSTYLE_STORE_BYTES")->check(CLI::NonNegativeNumber)->capture_default_str();
  app.add_option("--tls-cert", c.tls_cert_file, "TLS certificate chain (PEM); with --tls-key")
      ->envname("MOTIONSTYLE_TLS_CERT")->check(CLI::ExistingFile);
  app.add_option("--tls-key", c.tls_key_file, "TLS private key (PEM); with --tls-cert")
      ->envname("MOTIONSTYLE_TLS_KEY")->check(CLI::ExistingFile);
  app.add_option("--auth-token", c.service.auth_tokens,
                 "require 'authorization: Bearer TOKEN' on every StyleService call (health is exempt); "
                 "several tokens (one per client, say): repeat the flag or separate them with commas")
      ->envname("MOTIONSTYLE_AUTH_TOKEN")->delimiter(',');
  app.add_option("--max-streams-per-token", c.service.max_streams_per_token,
                 "concurrent Stylize streams one --auth-token may hold (more: RESOURCE_EXHAUSTED; 0: only "
                 "--max-streams)")
      ->envname("MOTIONSTYLE_MAX_STREAMS_PER_TOKEN")->check(CLI::NonNegativeNumber)->capture_default_str();
  app.add_option("--grace-seconds", flags.grace_seconds, "on SIGTERM/SIGINT, time running RPCs get to finish")
      ->envname("MOTIONSTYLE_GRACE_SECONDS")->check(CLI::NonNegativeNumber)->capture_default_str();
  app.add_option("--log-format", flags.log_format, "log lines as text or json")
      ->envname("MOTIONSTYLE_LOG_FORMAT")->check(CLI::IsMember({"text", "json"}))->capture_default_str();
}

// Blocks SIGTERM and SIGINT in this thread and every thread started after (gRPC's), so
// that only the watcher receives them, with sigwait: no work in a signal handler.
sigset_t BlockShutdownSignals() {
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  return signals;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("motionstyle-server: zero-shot motion style transfer over gRPC (motionstyle.v1.StyleService)");
  Flags flags;
  flags.config.model_path = motionstyle::DefaultModelPath();
  AddFlags(app, flags);
  CLI11_PARSE(app, argc, argv);

  motionstyle::server::InitLogging(flags.log_format == "json" ? motionstyle::server::LogFormat::kJson
                                                              : motionstyle::server::LogFormat::kText);
  const sigset_t signals = BlockShutdownSignals();
  auto server = motionstyle::server::StyleServer::Start(flags.config);
  if (!server.ok()) {
    motionstyle::server::LogEvent(spdlog::level::err, "cannot start",
                                  {motionstyle::server::Field("error", std::string(server.status().message()))});
    return 1;
  }
  std::thread watcher([&] {
    int signal = 0;
    sigwait(&signals, &signal);
    motionstyle::server::LogEvent(spdlog::level::info, "signal received",
                                  {motionstyle::server::Field("signal", signal == SIGTERM ? "SIGTERM" : "SIGINT")});
    (*server)->Shutdown(absl::Seconds(flags.grace_seconds));
  });
  (*server)->Wait();
  watcher.join();
  motionstyle::server::LogEvent(spdlog::level::info, "stopped", {});
  return 0;
}
