// The motionstyle.v1.StyleService implementation. The unary RPCs use gRPC's synchronous
// API. Stylize streams use its callback API: a stream is a reactor that gRPC's own threads
// run when a message arrives or a write completes, so no thread waits per stream (64
// streams on two cores would otherwise be 64 threads handing every message over). A
// stream reads one message at a time and reads the next only after its answer is written,
// so HTTP/2 flow control slows a client that sends faster than the server stylises instead
// of requests piling up in memory. Parallelism comes from concurrent streams.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <grpcpp/grpcpp.h>

#include "metrics.h"
#include "motionstyle/bvh.h"
#include "motionstyle/model.h"
#include "motionstyle/v1/style_service.grpc.pb.h"
#include "style_store.h"

namespace motionstyle::server {

// Limits and policy of the service (reported in ModelInfo.limits).
struct ServiceOptions {
  // Concurrent Stylize streams; one more is RESOURCE_EXHAUSTED. 256 is what two cores held
  // at 30 frames/s without an error for 5 minutes, using half a core (bench/RESULTS.md,
  // "Capacity"; README "Sizing"); each stream costs about 1 MB of the server's memory and no
  // thread.
  int max_streams = 256;
  // Frames in one Frames message (more: RESOURCE_EXHAUSTED), about 34 s at 30 frames/s;
  // bounds the work and memory one message can ask for.
  int max_frames_per_message = 1024;
  // gRPC's receive limit for one message; the builder enforces it (RESOURCE_EXHAUSTED).
  int max_message_bytes = 16 << 20;
  // Frames per Stylize stream, 0 for unlimited (games stream endlessly; memory per stream
  // is bounded by the stylizer, not by the stream's length).
  long max_stream_frames = 0;
  // Frames of a registered style at the model's rate: 2 minutes at 30 frames/s, ~15 MB of
  // bank. The minimum is one patch (DefaultPatchFrames).
  int max_style_frames = 3600;
  // A stream that waits on its client this long (no message arrives, or a reply is not
  // read: flow control holds the write) is ended with DEADLINE_EXCEEDED, so an idle or stuck
  // client does not hold a stream slot forever. 0: never. A game paused for longer should
  // half-close and open a new stream.
  double stream_idle_seconds = 60;
  // When not empty, every RPC of this service needs "authorization: Bearer <token>" with one
  // of these tokens (one per client or tenant, say); compared in constant time.
  std::vector<std::string> auth_tokens;
  // Concurrent Stylize streams one token may hold; one more is RESOURCE_EXHAUSTED, so one
  // client cannot take every slot of max_streams. 0: only max_streams bounds them. Needs
  // auth_tokens (without them there is no token to count by).
  int max_streams_per_token = 0;
  // The bank of StreamOptions::neutral_prior for streams without source_statistics_style_id
  // (StyleServer::Start builds it from ServerConfig::neutral_prior_path); null: none.
  std::shared_ptr<const StyleBank> neutral_prior;
};

class StyleServiceImpl final : public v1::StyleService::WithCallbackMethod_Stylize<v1::StyleService::Service> {
 public:
  // `model`, `store` and `metrics` must outlive the service.
  StyleServiceImpl(const Model& model, StyleStore* store, Metrics* metrics, ServiceOptions options);
  ~StyleServiceImpl() override;  // stops the idle watchdog

  grpc::Status GetModelInfo(grpc::ServerContext* context, const v1::GetModelInfoRequest* request,
                            v1::ModelInfo* response) override;
  grpc::Status RegisterStyle(grpc::ServerContext* context, const v1::RegisterStyleRequest* request,
                             v1::StyleInfo* response) override;
  grpc::Status ListStyles(grpc::ServerContext* context, const v1::ListStylesRequest* request,
                          v1::ListStylesResponse* response) override;
  grpc::Status GetStyle(grpc::ServerContext* context, const v1::GetStyleRequest* request,
                        v1::StyleInfo* response) override;
  grpc::Status DeleteStyle(grpc::ServerContext* context, const v1::DeleteStyleRequest* request,
                           v1::DeleteStyleResponse* response) override;
  grpc::ServerBidiReactor<v1::StylizeRequest, v1::StylizeResponse>* Stylize(grpc::CallbackServerContext* context) override;

  int active_streams() const { return active_streams_.load(); }

 private:
  class RpcScope;
  class StreamSlot;
  class StylizeReactor;
  struct Stream;

  // OK when the call carries one of auth_tokens (or none are set); `token` gets its index
  // (-1 without tokens).
  grpc::Status Authorize(const grpc::ServerContextBase& context, int* token = nullptr) const;
  grpc::Status DoRegisterStyle(const v1::RegisterStyleRequest& request, v1::StyleInfo* response);
  grpc::Status OpenStream(const v1::StylizeConfig& config, Stream* stream);
  grpc::Status PushFrames(const v1::Frames& frames, Stream* stream, v1::StylizeResponse* response);
  grpc::Status ApplyControl(const v1::Control& control, Stream* stream);
  // Latency metrics of the output frames about to be sent.
  void ObserveSent(const Stream& stream, const v1::StylizeResponse& response) const;
  // The idle watchdog: every open stream is listed; a thread ends those idle too long.
  void AddStream(StylizeReactor* stream);
  void RemoveStream(StylizeReactor* stream);
  void WatchIdleStreams();

  const Model& model_;
  StyleStore* const store_;
  Metrics* const metrics_;
  const ServiceOptions options_;
  const Bvh default_layout_;
  const int lookahead_;
  const int low_latency_lookahead_;
  std::atomic<int> active_streams_{0};
  std::unique_ptr<std::atomic<int>[]> token_streams_;  // per auth_tokens entry
  std::mutex streams_mu_;  // before a stream's own mutex, never after
  std::set<StylizeReactor*> streams_;
  std::condition_variable stop_watchdog_;
  bool stopping_ = false;
  std::thread watchdog_;
};

}  // namespace motionstyle::server
