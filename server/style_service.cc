#include "style_service.h"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <memory>
#include <mutex>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "channel_layout.h"
#include "logging.h"
#include "motionstyle/body_mask.h"
#include "motionstyle/model_rig.h"
#include "motionstyle/rig_stream.h"
#include "motionstyle/stream_stylizer.h"
#include "skeleton_wire.h"

namespace motionstyle::server {
namespace {

using grpc::Status;
using grpc::StatusCode;

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

Status FromAbsl(const absl::Status& status) {
  return Status(static_cast<StatusCode>(status.code()), std::string(status.message()));
}

Status Invalid(const std::string& message) { return Status(StatusCode::INVALID_ARGUMENT, message); }

Status UnknownStyle(const std::string& id) {
  return Status(StatusCode::NOT_FOUND, absl::StrCat("style ", id, " is not registered on this server: register it and retry"));
}

// Equal, in time that depends on the longer length only: no early exit at the first
// differing byte or on a length mismatch, so the time a wrong token takes says nothing of
// how much of it was right.
bool TokensMatch(std::string_view got, std::string_view expected) {
  unsigned diff = got.size() == expected.size() ? 0 : 1;
  const std::size_t n = std::max(got.size(), expected.size());
  for (std::size_t i = 0; i < n; ++i) {
    const unsigned char a = i < got.size() ? static_cast<unsigned char>(got[i]) : 0;
    const unsigned char b = i < expected.size() ? static_cast<unsigned char>(expected[i]) : 0;
    diff |= a ^ b;
  }
  return diff == 0;
}

const char* CodeName(StatusCode code) {
  static const char* const kNames[] = {"OK",      "CANCELLED",          "UNKNOWN",           "INVALID_ARGUMENT",
                                       "DEADLINE_EXCEEDED", "NOT_FOUND", "ALREADY_EXISTS", "PERMISSION_DENIED",
                                       "RESOURCE_EXHAUSTED", "FAILED_PRECONDITION", "ABORTED", "OUT_OF_RANGE",
                                       "UNIMPLEMENTED", "INTERNAL", "UNAVAILABLE", "DATA_LOSS", "UNAUTHENTICATED"};
  const int i = static_cast<int>(code);
  return i >= 0 && i <= 16 ? kNames[i] : "UNKNOWN";
}

void FillStyleInfo(const StyleSummary& summary, v1::StyleInfo* info) {
  info->set_style_id(summary.id);
  info->set_name(summary.name);
  info->set_frames(summary.frames);
  info->set_cadence(summary.cadence);
  info->set_memory_bytes(static_cast<std::int64_t>(summary.memory_bytes));
}

StreamOptions LatencyOptions(bool low_latency) {
  StreamOptions options;
  options.low_latency = low_latency;
  return options;
}

// Arrival times of the most recent input frames, to measure each output frame's latency
// from the last input frame it depends on. Bounded: older frames share the oldest time kept.
class ArrivalLog {
 public:
  void Add(long frames, double time) {
    for (long i = 0; i < frames; ++i) times_[static_cast<std::size_t>(count_++ % kCapacity)] = time;
  }
  // Arrival of input frame `frame` (clamped to the frames seen and the frames kept).
  double At(long frame) const {
    frame = std::clamp(frame, std::max(0L, count_ - kCapacity), count_ - 1);
    return times_[static_cast<std::size_t>(frame % kCapacity)];
  }
  long count() const { return count_; }

 private:
  static constexpr long kCapacity = 1024;  // 34 s at 30 frames/s, 8 KB
  std::vector<double> times_ = std::vector<double>(kCapacity, 0.0);
  long count_ = 0;
};

}  // namespace

// Per RPC: the bearer-token check, then on exit one log line (method, code, duration, peer)
// and the request counter.
class StyleServiceImpl::RpcScope {
 public:
  RpcScope(const StyleServiceImpl& service, const char* method, const grpc::ServerContextBase& context)
      : service_(service), method_(method), context_(context), start_(Now()) {}

  Status Finish(Status status) {
    const char* code = CodeName(status.error_code());
    // A stream whose deadline passed is reported to the client as DEADLINE_EXCEEDED by gRPC.
    if (status.error_code() == StatusCode::CANCELLED && context_.deadline() <= std::chrono::system_clock::now())
      code = "DEADLINE_EXCEEDED";
    if (service_.metrics_ != nullptr) service_.metrics_->CountRequest(method_, code);
    std::vector<LogField> fields = {Field("method", method_), Field("code", code),
                                    Field("ms", 1000 * (Now() - start_)), Field("peer", context_.peer())};
    fields.insert(fields.end(), extra_.begin(), extra_.end());
    if (!status.ok()) fields.push_back(Field("error", status.error_message()));
    LogEvent(status.ok() ? spdlog::level::info : spdlog::level::warn, "rpc", fields);
    return status;
  }
  void Note(LogField field) { extra_.push_back(std::move(field)); }

 private:
  const StyleServiceImpl& service_;
  const std::string method_;
  const grpc::ServerContextBase& context_;
  const double start_;
  std::vector<LogField> extra_;
};

// One of --max-streams stream slots (and of its token's --max-streams-per-token), held for
// a stream's life.
class StyleServiceImpl::StreamSlot {
 public:
  explicit StreamSlot(StyleServiceImpl& service) : service_(service) {}
  ~StreamSlot() { Release(); }
  // Takes a slot for a stream authorised with token `token` (-1: none), or says which limit
  // is reached.
  Status Acquire(int token) {
    const ServiceOptions& options = service_.options_;
    if (++service_.active_streams_ > options.max_streams) {
      --service_.active_streams_;
      return Status(StatusCode::RESOURCE_EXHAUSTED,
                    absl::StrCat("the server is at its limit of ", options.max_streams,
                                 " concurrent streams: retry later or on another replica"));
    }
    if (token >= 0 && options.max_streams_per_token > 0 &&
        ++service_.token_streams_[token] > options.max_streams_per_token) {
      --service_.token_streams_[token];
      --service_.active_streams_;
      return Status(StatusCode::RESOURCE_EXHAUSTED,
                    absl::StrCat("this bearer token holds its limit of ", options.max_streams_per_token,
                                 " concurrent streams (--max-streams-per-token): end one and retry"));
    }
    acquired_ = true;
    token_ = options.max_streams_per_token > 0 ? token : -1;
    if (service_.metrics_ != nullptr) service_.metrics_->StreamOpened();
    return Status::OK;
  }
  // Gives the slot back (once): before a stream's status is sent, so a client that sees its
  // stream end can open the next one at once.
  void Release() {
    if (!acquired_) return;
    acquired_ = false;
    --service_.active_streams_;
    if (token_ >= 0) --service_.token_streams_[token_];
    if (service_.metrics_ != nullptr) service_.metrics_->StreamClosed();
  }

 private:
  StyleServiceImpl& service_;
  bool acquired_ = false;
  int token_ = -1;
};

// What one Stylize stream holds. The styles' shared pointers keep their banks alive while
// the stylizer uses them, even if they are evicted or deleted meanwhile.
struct StyleServiceImpl::Stream {
  std::vector<std::shared_ptr<const StoredStyle>> styles;  // config styles, then added ones
  std::shared_ptr<const StoredStyle> source_prior;
  std::unique_ptr<StreamStylizer> stylizer;
  Bvh layout;
  // A rig that is not the model's skeleton, retargeted onto the model and back.
  std::unique_ptr<RigStream> rig;
  std::unique_ptr<FrameDecoder> decoder;
  std::unique_ptr<FrameEncoder> encoder;
  ArrivalLog arrivals;
  double frame_rate = 30;
  int lookahead = 0;
  double flush_time = 0;  // when the client half-closed (the tail depends on that)
};

StyleServiceImpl::StyleServiceImpl(const Model& model, StyleStore* store, Metrics* metrics, ServiceOptions options)
    : model_(model),
      store_(store),
      metrics_(metrics),
      options_(std::move(options)),
      default_layout_(DefaultChannelLayout(model.layout)),
      lookahead_(StreamStylizer::Lookahead(model, LatencyOptions(false))),
      low_latency_lookahead_(StreamStylizer::Lookahead(model, LatencyOptions(true))),
      token_streams_(std::make_unique<std::atomic<int>[]>(options_.auth_tokens.size())) {
  // Eigen's GEMM threads spin while they wait, and parallelism comes from concurrent
  // streams anyway. Eigen keeps this setting in a plain global that its products read, so it
  // is written once per process, before any service's threads run (TSan saw a second
  // server's constructor write it while the first one's streams read it).
  static std::once_flag eigen_threads;
  std::call_once(eigen_threads, [] { Eigen::setNbThreads(1); });
  if (options_.stream_idle_seconds > 0) watchdog_ = std::thread([this] { WatchIdleStreams(); });
}

StyleServiceImpl::~StyleServiceImpl() {
  {
    std::lock_guard<std::mutex> lock(streams_mu_);
    stopping_ = true;
  }
  stop_watchdog_.notify_all();
  if (watchdog_.joinable()) watchdog_.join();
}

Status StyleServiceImpl::Authorize(const grpc::ServerContextBase& context, int* token) const {
  if (token != nullptr) *token = -1;
  if (options_.auth_tokens.empty()) return Status::OK;
  const auto& metadata = context.client_metadata();
  auto it = metadata.find("authorization");
  if (it == metadata.end()) return Status(StatusCode::UNAUTHENTICATED, "missing 'authorization: Bearer <token>' metadata");
  const std::string_view got(it->second.data(), it->second.size());
  // Every token is compared, whichever matches: the time says nothing of which one did.
  int match = -1;
  for (std::size_t i = 0; i < options_.auth_tokens.size(); ++i)
    if (TokensMatch(got, "Bearer " + options_.auth_tokens[i]) && match < 0) match = static_cast<int>(i);
  if (match < 0) return Status(StatusCode::UNAUTHENTICATED, "the bearer token is not valid");
  if (token != nullptr) *token = match;
  return Status::OK;
}

Status StyleServiceImpl::GetModelInfo(grpc::ServerContext* context, const v1::GetModelInfoRequest*,
                                      v1::ModelInfo* response) {
  RpcScope scope(*this, "GetModelInfo", *context);
  if (Status auth = Authorize(*context); !auth.ok()) return scope.Finish(auth);
  response->set_model_id(model_.id);
  response->set_frame_rate(model_.layout.frame_rate);
  *response->mutable_skeleton() = SkeletonProtoFromBvh(default_layout_);
  response->set_channels_per_frame(ChannelsPerFrame(default_layout_));
  response->set_lookahead_frames(lookahead_);
  response->set_low_latency_lookahead_frames(low_latency_lookahead_);
  v1::Limits* limits = response->mutable_limits();
  limits->set_max_frames_per_message(options_.max_frames_per_message);
  limits->set_max_message_bytes(options_.max_message_bytes);
  limits->set_max_stream_frames(options_.max_stream_frames);
  limits->set_max_concurrent_streams(options_.max_streams);
  limits->set_max_concurrent_streams_per_token(options_.max_streams_per_token);
  limits->set_max_style_frames(options_.max_style_frames);
  limits->set_min_style_frames(DefaultPatchFrames(model_.layout.frame_rate));
  limits->set_max_store_bytes(static_cast<int64_t>(store_->store_bytes()));
  limits->set_stream_idle_seconds(options_.stream_idle_seconds);
  for (const auto& [key, value] : model_.provenance) (*response->mutable_provenance())[key] = value;
  for (int r = 0; r < kNumRoles; ++r) response->add_roles(std::string(RoleName(static_cast<Role>(r))));
  for (const std::string& name : RigConventionNames()) response->add_rig_conventions(name);
  return scope.Finish(Status::OK);
}

Status StyleServiceImpl::RegisterStyle(grpc::ServerContext* context, const v1::RegisterStyleRequest* request,
                                       v1::StyleInfo* response) {
  RpcScope scope(*this, "RegisterStyle", *context);
  if (Status auth = Authorize(*context); !auth.ok()) return scope.Finish(auth);
  Status status = DoRegisterStyle(*request, response);
  if (status.ok()) scope.Note(Field("style_id", response->style_id()));
  return scope.Finish(status);
}

Status StyleServiceImpl::DoRegisterStyle(const v1::RegisterStyleRequest& request, v1::StyleInfo* response) {
  absl::StatusOr<Clip> clip;
  if (request.has_bvh_text()) {
    BvhLimits limits;
    limits.max_bytes = static_cast<std::size_t>(options_.max_message_bytes);
    auto bvh = ParseBvh(request.bvh_text(), "bvh_text", limits);
    if (!bvh.ok()) return FromAbsl(bvh.status());
    clip = ClipFromBvh(*bvh);
  } else if (request.has_frames()) {
    clip = ClipFromFrames(default_layout_, model_.layout.frame_rate, request.frames());
  } else {
    return Invalid("give the style as bvh_text or frames");
  }
  if (!clip.ok()) return FromAbsl(clip.status());
  // Canonical frames: the model's skeleton and rate, whatever the file's rig and rate.
  auto canonical = CanonicalClip(model_, *clip, RigOptionsFromProto(request.rig()));
  if (!canonical.ok()) return Invalid(absl::StrCat("the style clip: ", canonical.status().message()));
  *clip = *std::move(canonical);
  const double rate = model_.layout.frame_rate;
  if (clip->num_frames > options_.max_style_frames)
    return Invalid(absl::StrCat("the style clip is too long: ", clip->num_frames, " frames at ", rate,
                                " frames/s, at most ", options_.max_style_frames));

  const std::string id = StyleIdOf(model_.id, *clip);
  std::shared_ptr<const StoredStyle> existing = store_->Get(id);
  // A bank stored by an earlier version (style_bank.h StyleBankIsCurrent) is built again, so
  // registering its clip again brings the gesture and standing terms to it.
  if (existing != nullptr && !StyleBankIsCurrent(model_, existing->bank)) existing = nullptr;
  if (existing != nullptr && (request.name().empty() || request.name() == existing->name)) {
    FillStyleInfo(*store_->Describe(id), response);
    return Status::OK;
  }
  StyleBank bank;
  if (existing != nullptr) {
    bank = existing->bank;  // only the name changes
  } else {
    auto built = BuildStyleBank(model_, *clip);
    if (!built.ok()) return FromAbsl(built.status());
    bank = *std::move(built);
  }
  auto stored = store_->Put(id, request.name(), std::move(bank));
  if (!stored.ok()) return FromAbsl(stored.status());
  FillStyleInfo({id, (*stored)->name, (*stored)->bank.clip_frames, (*stored)->bank.cadence,
                 (*stored)->bank.MemoryBytes()},
                response);
  return Status::OK;
}

Status StyleServiceImpl::ListStyles(grpc::ServerContext* context, const v1::ListStylesRequest*,
                                    v1::ListStylesResponse* response) {
  RpcScope scope(*this, "ListStyles", *context);
  if (Status auth = Authorize(*context); !auth.ok()) return scope.Finish(auth);
  for (const StyleSummary& summary : store_->List()) FillStyleInfo(summary, response->add_styles());
  return scope.Finish(Status::OK);
}

Status StyleServiceImpl::GetStyle(grpc::ServerContext* context, const v1::GetStyleRequest* request,
                                  v1::StyleInfo* response) {
  RpcScope scope(*this, "GetStyle", *context);
  if (Status auth = Authorize(*context); !auth.ok()) return scope.Finish(auth);
  std::optional<StyleSummary> summary = store_->Describe(request->style_id());
  if (!summary) return scope.Finish(UnknownStyle(request->style_id()));
  FillStyleInfo(*summary, response);
  return scope.Finish(Status::OK);
}

Status StyleServiceImpl::DeleteStyle(grpc::ServerContext* context, const v1::DeleteStyleRequest* request,
                                     v1::DeleteStyleResponse* response) {
  RpcScope scope(*this, "DeleteStyle", *context);
  if (Status auth = Authorize(*context); !auth.ok()) return scope.Finish(auth);
  response->set_deleted(store_->Delete(request->style_id()));
  return scope.Finish(Status::OK);
}

// One Stylize stream: read the config, then one message at a time (frames or a control),
// answer, read the next; the half-close flushes the tail. gRPC runs these reactions on its
// threads, one at a time per stream; at most one read or write is outstanding, and every
// way out goes through End, once. The idle watchdog (WatchIdleStreams) may also end a stream
// that waits on its client: it and the reactions hold the stream's mutex, and a reaction
// that comes after the end (the outstanding read or write failing) does nothing.
class StyleServiceImpl::StylizeReactor final
    : public grpc::ServerBidiReactor<v1::StylizeRequest, v1::StylizeResponse> {
 public:
  StylizeReactor(StyleServiceImpl& service, grpc::CallbackServerContext* context)
      : service_(service), context_(context), scope_(service, "Stylize", *context), slot_(service) {
    service_.AddStream(this);
    std::lock_guard<std::mutex> lock(mu_);
    int token = -1;
    if (Status auth = service_.Authorize(*context_, &token); !auth.ok()) {
      End(auth);
    } else if (Status slot = slot_.Acquire(token); !slot.ok()) {
      End(slot);
    } else {
      Read();
    }
  }

  // Ends the stream when it has waited on its client (a read or a write outstanding) for
  // longer than `idle_seconds`; from the watchdog's thread. Skips a stream whose reaction
  // is running.
  void EndIfIdle(double now, double idle_seconds) {
    std::unique_lock<std::mutex> lock(mu_, std::try_to_lock);
    if (!lock.owns_lock() || ended_ || !waiting_ || now - waiting_since_ <= idle_seconds) return;
    if (service_.metrics_ != nullptr) service_.metrics_->IdleStreamEnded();
    End(Status(StatusCode::DEADLINE_EXCEEDED,
               absl::StrCat("the stream waited ", absl::StrFormat("%.1f", now - waiting_since_),
                            " s on the client (", waiting_for_, "), past the server's idle limit of ",
                            idle_seconds, " s (--stream-idle-seconds): half-close a paused stream and open a new one")));
  }

  void OnReadDone(bool ok) override {
    std::lock_guard<std::mutex> lock(mu_);
    waiting_ = false;
    if (ended_) return;
    Guarded([&] { ReadDone(ok); });
  }

  void OnWriteDone(bool ok) override {
    std::lock_guard<std::mutex> lock(mu_);
    waiting_ = false;
    if (ended_) return;
    Guarded([&] { WriteDone(ok); });
  }

  // A cancelled call (the client, or its deadline) fails the outstanding read or write,
  // whose reaction ends the stream: no work continues for a client that is gone.
  void OnCancel() override {}

  void OnDone() override {
    // gRPC calls this after the last reaction has returned, but that order goes through its
    // own (uninstrumented) queues: taking the reactions' mutex first makes it visible to
    // ThreadSanitizer, at the cost of one uncontended lock per stream.
    { std::lock_guard<std::mutex> lock(mu_); }
    service_.RemoveStream(this);
    delete this;
  }

 private:
  // Runs a reaction; an exception out of it ends the stream INTERNAL. gRPC's callback API
  // swallows exceptions, which would leave the stream open, holding its slot, until the
  // client's deadline (the request fuzzer found one: a mismatch message built from a bad
  // parent index).
  template <typename F>
  void Guarded(F&& reaction) {
    try {
      reaction();
    } catch (const std::exception& e) {
      End(Status(StatusCode::INTERNAL, absl::StrCat("internal error: ", e.what())));
    }
  }

  void ReadDone(bool ok) {
    // This thread's OpenMP regions (the engine parallelises some loops) run on it alone:
    // parallelism comes from the streams.
    omp_set_num_threads(1);
    if (!ok) return HalfClosed();
    if (!opened_) return Open();
    response_.Clear();
    Status status;
    switch (request_.message_case()) {
      case v1::StylizeRequest::kFrames:
        status = service_.PushFrames(request_.frames(), &stream_, &response_);
        break;
      case v1::StylizeRequest::kControl:
        status = service_.ApplyControl(request_.control(), &stream_);
        break;
      case v1::StylizeRequest::kConfig:
        status = Invalid("a config may only be the first message of a stream");
        break;
      default:
        status = Invalid("empty message: expected frames or a control");
    }
    if (!status.ok()) return End(status);
    if (response_.frames_size() == 0) return Read();
    service_.ObserveSent(stream_, response_);
    Write();
  }

  void WriteDone(bool ok) {
    if (!ok)
      return End(Status(StatusCode::CANCELLED, context_->IsCancelled() ? "the client cancelled or its deadline passed"
                                                                       : "the client went away"));
    if (flushed_) return End(Status::OK);
    Read();
  }

  void Open() {
    if (!request_.has_config()) return End(Invalid("the first message must be a config"));
    if (Status opened = service_.OpenStream(request_.config(), &stream_); !opened.ok()) return End(opened);
    opened_ = true;
    response_.Clear();
    response_.mutable_started()->set_lookahead_frames(stream_.lookahead);
    response_.mutable_started()->set_model_id(service_.model_.id);
    Write();
  }

  // The two ways to wait on the client, timed for the idle watchdog.
  void Read() {
    Wait("no message from it");
    StartRead(&request_);
  }
  void Write() {
    Wait("a reply it does not read");
    StartWrite(&response_);
  }
  void Wait(const char* what) {
    waiting_ = true;
    waiting_since_ = Now();
    waiting_for_ = what;
  }

  // The client half-closed (or the call ended): flush the tail.
  void HalfClosed() {
    if (context_->IsCancelled())
      return End(Status(StatusCode::CANCELLED, "the client cancelled or its deadline passed"));
    if (!opened_) return End(Status::OK);
    stream_.flush_time = Now();
    std::vector<StreamFrame> tail;
    stream_.stylizer->Finish(&tail);
    if (stream_.rig) stream_.rig->Out(&tail);
    response_.Clear();
    if (absl::Status encoded = stream_.encoder->Encode(tail, response_.mutable_frames()); !encoded.ok())
      return End(FromAbsl(encoded));
    for (v1::OutputFrame& frame : *response_.mutable_frames()) frame.set_released_by_frame(-1);
    if (response_.frames_size() == 0) return End(Status::OK);
    service_.ObserveSent(stream_, response_);
    flushed_ = true;
    Write();
  }

  void End(Status status) {
    if (ended_) return;
    ended_ = true;
    slot_.Release();
    Finish(scope_.Finish(std::move(status)));
  }

  StyleServiceImpl& service_;
  grpc::CallbackServerContext* const context_;
  RpcScope scope_;
  StreamSlot slot_;
  Stream stream_;
  v1::StylizeRequest request_;
  v1::StylizeResponse response_;
  bool opened_ = false, flushed_ = false, ended_ = false;
  std::mutex mu_;  // the reactions' and the watchdog's
  bool waiting_ = false;  // a read or write is outstanding
  double waiting_since_ = 0;
  const char* waiting_for_ = "";
};

void StyleServiceImpl::AddStream(StylizeReactor* stream) {
  std::lock_guard<std::mutex> lock(streams_mu_);
  streams_.insert(stream);
}

void StyleServiceImpl::RemoveStream(StylizeReactor* stream) {
  std::lock_guard<std::mutex> lock(streams_mu_);
  streams_.erase(stream);
}

void StyleServiceImpl::WatchIdleStreams() {
  const double idle = options_.stream_idle_seconds;
  const auto period = std::chrono::duration<double>(std::clamp(idle / 4, 0.05, 1.0));
  std::unique_lock<std::mutex> lock(streams_mu_);
  while (!stop_watchdog_.wait_for(lock, period, [this] { return stopping_; })) {
    const double now = Now();
    for (StylizeReactor* stream : streams_) stream->EndIfIdle(now, idle);
  }
}

grpc::ServerBidiReactor<v1::StylizeRequest, v1::StylizeResponse>* StyleServiceImpl::Stylize(
    grpc::CallbackServerContext* context) {
  return new StylizeReactor(*this, context);
}

Status StyleServiceImpl::OpenStream(const v1::StylizeConfig& config, Stream* stream) {
  if (config.styles_size() == 0) return Invalid("the config names no style");
  std::vector<WeightedStyle> weighted;
  bool any_weight = false;
  for (const v1::WeightedStyle& ws : config.styles()) {
    std::shared_ptr<const StoredStyle> style = store_->Get(ws.style_id());
    if (style == nullptr) return UnknownStyle(ws.style_id());
    if (!(ws.weight() >= 0) || !std::isfinite(ws.weight()))
      return Invalid(absl::StrCat("style ", ws.style_id(), ": weight ", ws.weight(), " is not a finite number >= 0"));
    any_weight |= ws.weight() > 0;
    auto mask = MakeBodyMask(model_, ws.parts());
    if (!mask.ok()) return Invalid(absl::StrCat("style ", ws.style_id(), ": parts: ", mask.status().message()));
    auto stance = StanceFromProto(ws.stance());
    if (!stance.ok()) return Invalid(absl::StrCat("style ", ws.style_id(), ": ", stance.status().message()));
    weighted.push_back({&style->bank, Curve::Constant(ws.weight()), *std::move(mask), *stance});
    stream->styles.push_back(std::move(style));
  }
  // All weights unset (0): the styles weigh the same.
  if (!any_weight)
    for (WeightedStyle& w : weighted) w.weight = Curve::Constant(1);

  StreamOptions options;
  options.elastic = !config.rigid();
  options.low_latency = config.low_latency();
  options.clean_up_feet = !config.no_foot_cleanup();
  options.keep_gestures = !config.no_gesture_keeping();
  options.keep_standing = !config.no_standing_keeping();
  // Bounded before anything is sized by it (a stream on another rig keeps that much past).
  if (!(config.max_warp_seconds() >= 0 && config.max_warp_seconds() <= kMaxWarpSeconds))
    return Invalid(absl::StrCat("max_warp_seconds must be in [0, ", kMaxWarpSeconds, "] (0: the default of 2 s), got ",
                                config.max_warp_seconds()));
  if (config.max_warp_seconds() > 0) options.max_warp_seconds = config.max_warp_seconds();
  options.strength = config.has_strength() || config.strength() != 0 ? config.strength() : 1.0;
  if (!config.source_statistics_style_id().empty()) {
    stream->source_prior = store_->Get(config.source_statistics_style_id());
    if (stream->source_prior == nullptr) return UnknownStyle(config.source_statistics_style_id());
    options.source_prior = &stream->source_prior->bank;
  }
  options.neutral_prior = options_.neutral_prior.get();

  if (config.has_input_skeleton() && config.input_skeleton().joints_size() > 0) {
    auto input = LayoutFromProto(config.input_skeleton(), model_.layout);
    if (!input.ok()) return FromAbsl(input.status());
    stream->layout = std::move(input->layout);
    {
      // Every given skeleton goes through the rig edge: another rig is retargeted, the model's
      // own joints in other units or another up axis converted, and in cm +Y up passed
      // through (BindRig decides, at the first frames). Refuse a skeleton that is no humanoid
      // now, not at the first frames.
      const RigOptions rig = RigOptionsFromProto(config.input_rig());
      if (absl::Status checked = RigStream::CheckRig(SkeletonFromBvh(stream->layout), model_.layout.frame_rate, rig);
          !checked.ok())
        return Invalid(absl::StrCat("input skeleton: ", checked.message()));
      // An output frame shows a source time at most the lookahead plus the elastic drift
      // (and a second) behind the newest input frame.
      const int keep = StreamStylizer::Lookahead(model_, options) +
                       static_cast<int>(std::ceil((options.max_warp_seconds + 1) * model_.layout.frame_rate));
      stream->rig = std::make_unique<RigStream>(model_, rig, keep);
    }
  } else {
    stream->layout = default_layout_;
  }
  auto stylizer = StreamStylizer::Create(model_, weighted, Curve::Constant(options.strength), options);
  if (!stylizer.ok()) return FromAbsl(stylizer.status());
  stream->stylizer = *std::move(stylizer);
  stream->frame_rate = model_.layout.frame_rate;
  stream->lookahead = stream->stylizer->Lookahead();
  auto format = FrameFormatFromProto(config.frame_format());
  if (!format.ok()) return Invalid(std::string(format.status().message()));
  auto decoder = FrameDecoder::Create(stream->layout, stream->frame_rate, *format);
  if (!decoder.ok()) return FromAbsl(decoder.status());
  stream->decoder = std::make_unique<FrameDecoder>(*std::move(decoder));
  stream->encoder = std::make_unique<FrameEncoder>(SkeletonFromBvh(stream->layout), stream->layout, *format);
  return Status::OK;
}

Status StyleServiceImpl::PushFrames(const v1::Frames& frames, Stream* stream, v1::StylizeResponse* response) {
  const double arrival = Now();
  if (frames.count() > options_.max_frames_per_message)
    return Status(StatusCode::RESOURCE_EXHAUSTED, absl::StrCat("a message carries ", frames.count(), " frames, at most ",
                                                             options_.max_frames_per_message));
  auto decoded = stream->decoder->Decode(frames);
  if (!decoded.ok()) return FromAbsl(decoded.status());
  const Clip& clip = **decoded;
  if (clip.num_frames > options_.max_frames_per_message)
    return Status(StatusCode::RESOURCE_EXHAUSTED, absl::StrCat("a message carries ", clip.num_frames,
                                                             " frames, at most ", options_.max_frames_per_message));
  if (options_.max_stream_frames > 0 && stream->arrivals.count() + clip.num_frames > options_.max_stream_frames)
    return Status(StatusCode::RESOURCE_EXHAUSTED,
                  absl::StrCat("the stream is past its limit of ", options_.max_stream_frames, " frames"));
  std::vector<StreamFrame> out;
  if (stream->rig) {
    auto on_model = stream->rig->In(clip);
    if (!on_model.ok()) return Invalid(absl::StrCat("input skeleton: ", on_model.status().message()));
    if (absl::Status pushed = stream->stylizer->Push(**on_model, &out); !pushed.ok()) return FromAbsl(pushed);
    stream->rig->Out(&out);
  } else if (absl::Status pushed = stream->stylizer->Push(clip, &out); !pushed.ok()) {
    return FromAbsl(pushed);
  }
  stream->arrivals.Add(clip.num_frames, arrival);
  const int before = response->frames_size();
  if (absl::Status encoded = stream->encoder->Encode(out, response->mutable_frames()); !encoded.ok())
    return FromAbsl(encoded);
  // This message's last frame released them (the stream decides after each frame, so with one
  // frame per message this is exact).
  for (int i = before; i < response->frames_size(); ++i)
    response->mutable_frames(i)->set_released_by_frame(stream->arrivals.count() - 1);
  return Status::OK;
}

Status StyleServiceImpl::ApplyControl(const v1::Control& control, Stream* stream) {
  const double over = control.over_seconds();
  if (!(over >= 0) || !std::isfinite(over)) return Invalid("control: over_seconds must be a finite number >= 0");
  switch (control.change_case()) {
    case v1::Control::kStrength:
      return FromAbsl(stream->stylizer->SetStrength(control.strength(), over));
    case v1::Control::kWeights: {
      const auto& w = control.weights().weights();
      return FromAbsl(stream->stylizer->SetWeights(std::vector<double>(w.begin(), w.end()), over));
    }
    case v1::Control::kTransitionToStyleId: {
      std::shared_ptr<const StoredStyle> style = store_->Get(control.transition_to_style_id());
      if (style == nullptr) return UnknownStyle(control.transition_to_style_id());
      const int index = stream->stylizer->AddStyle(&style->bank);
      stream->styles.push_back(std::move(style));
      std::vector<double> weights(stream->styles.size(), 0.0);
      weights[static_cast<std::size_t>(index)] = 1;
      return FromAbsl(stream->stylizer->SetWeights(weights, over));
    }
    case v1::Control::kParts: {
      std::vector<BodyMask> masks;
      for (const std::string& parts : control.parts().parts()) {
        auto mask = MakeBodyMask(model_, parts);
        if (!mask.ok()) return Invalid(absl::StrCat("control: parts ", masks.size(), ": ", mask.status().message()));
        masks.push_back(*std::move(mask));
      }
      const absl::Status set = stream->stylizer->SetMasks(masks, over);
      if (!set.ok()) return FromAbsl(absl::Status(set.code(), absl::StrCat("control: parts: ", set.message())));
      return Status::OK;
    }
    default:
      return Invalid("control: no change given (strength, weights, transition_to_style_id or parts)");
  }
}

void StyleServiceImpl::ObserveSent(const Stream& stream, const v1::StylizeResponse& response) const {
  if (metrics_ == nullptr) return;
  const double now = Now();
  for (const v1::OutputFrame& frame : response.frames()) {
    // From the arrival of the input frame that released this output (the half-close for the tail).
    const double depends_on =
        frame.released_by_frame() < 0 ? stream.flush_time : stream.arrivals.At(frame.released_by_frame());
    metrics_->ObserveFrameLatency(std::max(0.0, now - depends_on));
  }
  metrics_->CountFrames(response.frames_size());
}

}  // namespace motionstyle::server
