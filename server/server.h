// A running motionstyle server: the model, the style store, the metrics and the gRPC
// server with the StyleService, the standard health service and reflection. main() and the
// tests start it the same way.
#pragma once

#include <atomic>
#include <cstddef>
#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "metrics.h"
#include "motionstyle/model.h"
#include "style_service.h"
#include "style_store.h"

namespace motionstyle::server {

struct ServerConfig {
  std::string listen = "0.0.0.0:50051";  // HOST:PORT (port 0 picks a free one) or unix:PATH
  // The model: `model` when set (tests share one), else loaded from `model_path`.
  std::shared_ptr<const Model> model;
  std::string model_path;
  // The neutral walk streams without registered source statistics whiten with
  // (StreamOptions::neutral_prior); any humanoid rig. Empty: the first style's statistics.
  std::string neutral_prior_path = DefaultNeutralPriorPath();
  std::string store_directory;            // empty: styles in memory only
  std::string metrics_address;            // HOST:PORT for /metrics; empty: not served
  std::size_t cache_bytes = std::size_t{256} << 20;  // ~200 ten-second styles
  std::size_t store_bytes = 0;  // bound on the store directory's style files; 0: none
  std::string tls_cert_file, tls_key_file;  // both or neither: TLS instead of plaintext
  ServiceOptions service;
};

class StyleServer {
 public:
  // Loads the model, opens the store, binds and starts serving; health says SERVING for
  // the overall server and for "motionstyle.v1.StyleService" once this returns. Errors name
  // what failed (model file, neutral prior, store directory, TLS files, an address that
  // cannot be bound).
  static absl::StatusOr<std::unique_ptr<StyleServer>> Start(const ServerConfig& config);
  ~StyleServer();  // shuts down at once if Shutdown was not called

  // The port actually bound (the chosen one when the configuration asked for port 0) and
  // "HOST:PORT" with it; a Unix domain socket's address as configured (its port means nothing).
  int port() const { return port_; }
  const std::string& address() const { return address_; }
  // The metrics' HTTP port, 0 when they are not served.
  int metrics_port() const { return metrics_port_; }

  // A channel to this server through gRPC's in-process transport: every RPC takes the same
  // path as one from the network (authorisation, validation, the stream engine) without a
  // socket. For the request fuzzer.
  std::shared_ptr<grpc::Channel> InProcessChannel() { return server_->InProcessChannel(grpc::ChannelArguments()); }

  // Health NOT_SERVING, then stops accepting RPCs and waits up to `grace` for running ones
  // (streams included), then cancels what is left. Safe to call from any thread, once.
  void Shutdown(absl::Duration grace);
  // Blocks until the server has shut down.
  void Wait();

  const Model& model() const { return *model_; }
  StyleStore& store() { return *store_; }
  Metrics& metrics() { return *metrics_; }
  const StyleServiceImpl& service() const { return *service_; }

 private:
  StyleServer() = default;

  std::shared_ptr<const Model> model_;
  std::unique_ptr<Metrics> metrics_;
  std::unique_ptr<StyleStore> store_;
  std::unique_ptr<StyleServiceImpl> service_;
  std::unique_ptr<grpc::Server> server_;
  int port_ = 0;
  int metrics_port_ = 0;
  std::string address_;
  std::atomic<bool> shut_down_{false};
};

}  // namespace motionstyle::server
