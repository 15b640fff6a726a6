#include "server.h"

#include <chrono>
#include <utility>

#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "logging.h"
#include "motionstyle/model_rig.h"
#include "motionstyle/read_file.h"
#include "motionstyle/style_bank.h"

namespace motionstyle::server {
namespace {

constexpr char kServiceName[] = "motionstyle.v1.StyleService";

absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> Credentials(const ServerConfig& config) {
  if (config.tls_cert_file.empty() && config.tls_key_file.empty()) return grpc::InsecureServerCredentials();
  if (config.tls_cert_file.empty() || config.tls_key_file.empty())
    return absl::InvalidArgumentError("TLS needs both a certificate (--tls-cert) and a key (--tls-key)");
  auto cert = ReadWholeFile(config.tls_cert_file);
  if (!cert.ok()) return cert.status();
  auto key = ReadWholeFile(config.tls_key_file);
  if (!key.ok()) return key.status();
  grpc::SslServerCredentialsOptions options;
  options.pem_key_cert_pairs.push_back({*key, *cert});
  return grpc::SslServerCredentials(options);
}

// gRPC removes a Unix domain socket's file before binding to its path, so a second server
// given the path of a running one would take it over and leave the first unreachable. A
// socket file that a connection reaches is therefore refused here; one that refuses the
// connection is what a crashed server left, and gRPC replaces it.
absl::Status UnixSocketIsFree(const std::string& listen) {
  if (!absl::StartsWith(listen, "unix:")) return absl::OkStatus();
  const std::string path = listen.substr(5);
  struct stat st;
  if (::stat(path.c_str(), &st) != 0 || !S_ISSOCK(st.st_mode)) return absl::OkStatus();
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  if (path.size() >= sizeof(address.sun_path)) return absl::OkStatus();  // gRPC reports the length
  std::memcpy(address.sun_path, path.c_str(), path.size() + 1);
  const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
  if (fd < 0) return absl::OkStatus();
  const bool reached = ::connect(fd, reinterpret_cast<const sockaddr*>(&address), sizeof(address)) == 0;
  ::close(fd);
  if (reached)
    return absl::UnavailableError(absl::StrCat("cannot listen on ", listen,
                                               ": another process is listening on that socket"));
  return absl::OkStatus();
}

// `listen` with the port actually bound; a Unix domain socket's address (unix:PATH,
// unix-abstract:NAME) has no port and is returned as given.
std::string WithPort(const std::string& listen, int port) {
  if (absl::StartsWith(listen, "unix:") || absl::StartsWith(listen, "unix-abstract:")) return listen;
  const std::size_t colon = listen.rfind(':');
  return absl::StrCat(colon == std::string::npos ? listen : listen.substr(0, colon), ":", port);
}

// The style bank of the neutral walk at `path` (on any humanoid rig), for streams' priors.
absl::StatusOr<std::shared_ptr<const StyleBank>> NeutralPrior(const Model& model, const std::string& path) {
  const auto failed = [&](const absl::Status& s) {
    return absl::Status(s.code(), absl::StrCat("neutral prior ", path, " (--neutral-prior): ", s.message()));
  };
  auto bvh = ReadBvhFile(path);
  if (!bvh.ok()) return failed(bvh.status());
  auto clip = ClipFromBvh(*bvh);
  if (!clip.ok()) return failed(clip.status());
  auto canonical = CanonicalClip(model, *clip);
  if (!canonical.ok()) return failed(canonical.status());
  auto bank = BuildStyleBank(model, *canonical);
  if (!bank.ok()) return failed(bank.status());
  return std::make_shared<const StyleBank>(*std::move(bank));
}

}  // namespace

absl::StatusOr<std::unique_ptr<StyleServer>> StyleServer::Start(const ServerConfig& config) {
  std::unique_ptr<StyleServer> s(new StyleServer);
  s->model_ = config.model;
  if (s->model_ == nullptr) {
    auto model = LoadModel(config.model_path);
    if (!model.ok()) return model.status();
    s->model_ = std::make_shared<const Model>(*std::move(model));
  }
  ServiceOptions service = config.service;
  if (!config.neutral_prior_path.empty() && service.neutral_prior == nullptr) {
    auto prior = NeutralPrior(*s->model_, config.neutral_prior_path);
    if (!prior.ok()) return prior.status();
    service.neutral_prior = *std::move(prior);
  }
  s->metrics_ = std::make_unique<Metrics>();
  if (!config.metrics_address.empty()) {
    auto port = s->metrics_->Expose(config.metrics_address);
    if (!port.ok()) return port.status();
    s->metrics_port_ = *port;
    LogEvent(spdlog::level::info, absl::StrCat("metrics on http://", WithPort(config.metrics_address, *port), "/metrics"), {});
  }
  if (service.max_streams_per_token > 0 && service.auth_tokens.empty())
    return absl::InvalidArgumentError("--max-streams-per-token counts streams by their --auth-token, and there is none");
  for (const std::string& token : service.auth_tokens)
    if (token.empty()) return absl::InvalidArgumentError("an --auth-token is empty");
  if (config.store_bytes > 0 && config.store_directory.empty())
    return absl::InvalidArgumentError("--store-bytes bounds the store directory, and there is none (--store)");
  auto store =
      StyleStore::Open(*s->model_, config.store_directory, config.cache_bytes, s->metrics_.get(), config.store_bytes);
  if (!store.ok()) return store.status();
  s->store_ = *std::move(store);
  s->service_ = std::make_unique<StyleServiceImpl>(*s->model_, s->store_.get(), s->metrics_.get(), std::move(service));
  auto credentials = Credentials(config);
  if (!credentials.ok()) return credentials.status();

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  if (absl::Status free = UnixSocketIsFree(config.listen); !free.ok()) return free;
  grpc::ServerBuilder builder;
  builder.AddListeningPort(config.listen, *credentials, &s->port_);
  builder.RegisterService(s->service_.get());
  builder.SetMaxReceiveMessageSize(config.service.max_message_bytes);
  // The synchronous pool serves the unary RPCs and the health checks; streams hold no
  // thread (the callback API), so the stream limit, not this pool, is what refuses a stream.
  grpc::ResourceQuota quota("motionstyle");
  quota.SetMaxThreads(32);
  builder.SetResourceQuota(quota);
  s->server_ = builder.BuildAndStart();
  if (s->server_ == nullptr || s->port_ == 0)
    return absl::UnavailableError(absl::StrCat("cannot listen on ", config.listen));
  s->address_ = WithPort(config.listen, s->port_);
  grpc::HealthCheckServiceInterface* health = s->server_->GetHealthCheckService();
  health->SetServingStatus(kServiceName, true);
  health->SetServingStatus(true);
  LogEvent(spdlog::level::info, absl::StrCat("listening on ", s->address_),
           {Field("model_id", s->model_->id), Field("tls", config.tls_cert_file.empty() ? "no" : "yes"),
            Field("max_streams", static_cast<double>(config.service.max_streams)),
            Field("neutral_prior", config.neutral_prior_path.empty() ? "none" : config.neutral_prior_path)});
  return s;
}

StyleServer::~StyleServer() {
  if (server_ != nullptr && !shut_down_) Shutdown(absl::ZeroDuration());
  if (server_ != nullptr) server_->Wait();
}

void StyleServer::Shutdown(absl::Duration grace) {
  if (shut_down_.exchange(true)) return;
  server_->GetHealthCheckService()->Shutdown();
  LogEvent(spdlog::level::info, "shutting down", {Field("grace_seconds", absl::ToDoubleSeconds(grace))});
  server_->Shutdown(std::chrono::system_clock::now() + absl::ToChronoMilliseconds(grace));
}

void StyleServer::Wait() { server_->Wait(); }

}  // namespace motionstyle::server
