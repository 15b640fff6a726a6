#include "motionstyle/client.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <thread>

#include "absl/strings/str_cat.h"
#include "motionstyle/channel_frames.h"
#include "motionstyle/clip.h"
#include "motionstyle/read_file.h"
#include "skeleton_wire.h"

namespace motionstyle {

absl::Status FromGrpcStatus(const grpc::Status& status) {
  if (status.ok()) return absl::OkStatus();
  // gRPC and absl use the same numbers for the same codes.
  return absl::Status(static_cast<absl::StatusCode>(status.error_code()), status.error_message());
}

namespace {

double Milliseconds(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

}  // namespace

// ---------------------------------------------------------------------------------------
// StylizeStream

StylizeStream::~StylizeStream() {
  if (stream_ && !finished_) {
    context_->TryCancel();
    stream_->Finish().ok();
  }
}

bool StylizeStream::Start(const v1::StylizeConfig& config) {
  v1::StylizeRequest request;
  *request.mutable_config() = config;
  return stream_->Write(request);
}

bool StylizeStream::Write(const double* values, int count, int channels) {
  v1::StylizeRequest request;
  v1::Frames* frames = request.mutable_frames();
  frames->set_count(count);
  frames->mutable_values()->Add(values, values + static_cast<std::size_t>(count) * channels);
  return stream_->Write(request);
}

bool StylizeStream::Write(const v1::Frames& frames) {
  v1::StylizeRequest request;
  *request.mutable_frames() = frames;
  return stream_->Write(request);
}

bool StylizeStream::SetStrength(double strength, double over_seconds) {
  v1::Control control;
  control.set_over_seconds(over_seconds);
  control.set_strength(strength);
  return Control(control);
}

bool StylizeStream::SetWeights(const std::vector<double>& weights, double over_seconds) {
  v1::Control control;
  control.set_over_seconds(over_seconds);
  for (double w : weights) control.mutable_weights()->add_weights(w);
  return Control(control);
}

bool StylizeStream::SetParts(const std::vector<std::string>& parts, double over_seconds) {
  v1::Control control;
  control.set_over_seconds(over_seconds);
  for (const std::string& p : parts) control.mutable_parts()->add_parts(p);
  return Control(control);
}

bool StylizeStream::TransitionTo(const std::string& style_id, double over_seconds) {
  v1::Control control;
  control.set_over_seconds(over_seconds);
  control.set_transition_to_style_id(style_id);
  return Control(control);
}

bool StylizeStream::Control(const v1::Control& control) {
  v1::StylizeRequest request;
  *request.mutable_control() = control;
  return stream_->Write(request);
}

bool StylizeStream::WritesDone() { return stream_->WritesDone(); }

bool StylizeStream::Read(v1::StylizeResponse* response) { return stream_->Read(response); }

void StylizeStream::Cancel() { context_->TryCancel(); }

absl::Status StylizeStream::Finish() {
  if (finished_) return absl::FailedPreconditionError("stream already finished");
  finished_ = true;
  return FromGrpcStatus(stream_->Finish());
}

// ---------------------------------------------------------------------------------------
// Client

// gRPC's own retries (client.h, "Retries"): a call that fails UNAVAILABLE (no server
// listening, a connection that broke) before it got any reply is tried again, 5 attempts in
// all (gRPC's most), after waits of 0.5, 1, 2 and 4 s (+-20 %): 7.5 s in all to ride out a
// restart, then UNAVAILABLE.
// Every unary RPC is safe to repeat (a style's id is its content's hash); a stream is
// retried only until its first reply, after that its caller opens a new one.
constexpr char kRetryServiceConfig[] = R"({
  "methodConfig": [{
    "name": [{"service": "motionstyle.v1.StyleService"}],
    "retryPolicy": {
      "maxAttempts": 5,
      "initialBackoff": "0.5s",
      "maxBackoff": "4s",
      "backoffMultiplier": 2,
      "retryableStatusCodes": ["UNAVAILABLE"]
    }
  }]
})";

absl::StatusOr<std::unique_ptr<Client>> Client::Connect(const std::string& target,
                                                        const ClientOptions& options) {
  std::shared_ptr<grpc::ChannelCredentials> credentials;
  if (!options.tls_root_cert_file.empty()) {
    auto pem = ReadWholeFile(options.tls_root_cert_file);
    if (!pem.ok()) return pem.status();
    grpc::SslCredentialsOptions ssl;
    ssl.pem_root_certs = *pem;
    credentials = grpc::SslCredentials(ssl);
  } else {
    credentials = grpc::InsecureChannelCredentials();
  }
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(-1);  // the server bounds what it sends
  args.SetServiceConfigJSON(kRetryServiceConfig);
  if (!options.load_balancing_policy.empty()) args.SetLoadBalancingPolicyName(options.load_balancing_policy);
  auto channel = grpc::CreateCustomChannel(target, credentials, args);
  return std::unique_ptr<Client>(new Client(std::move(channel), options));
}

Client::Client(std::shared_ptr<grpc::Channel> channel, ClientOptions options)
    : channel_(std::move(channel)),
      stub_(v1::StyleService::NewStub(channel_)),
      health_(grpc::health::v1::Health::NewStub(channel_)),
      options_(std::move(options)) {}

Client::~Client() { async_streams_->CancelAllAndWait(); }

void Client::Prepare(grpc::ClientContext* context) const {
  if (!options_.bearer_token.empty()) context->AddMetadata("authorization", "Bearer " + options_.bearer_token);
  if (options_.deadline_seconds > 0) {
    context->set_deadline(std::chrono::system_clock::now() +
                          std::chrono::duration_cast<std::chrono::system_clock::duration>(
                              std::chrono::duration<double>(options_.deadline_seconds)));
  }
}

absl::StatusOr<v1::ModelInfo> Client::ModelInfo() {
  grpc::ClientContext context;
  Prepare(&context);
  v1::ModelInfo info;
  grpc::Status status = stub_->GetModelInfo(&context, v1::GetModelInfoRequest(), &info);
  if (!status.ok()) return FromGrpcStatus(status);
  std::lock_guard<std::mutex> lock(mutex_);
  model_info_ = info;
  return info;
}

absl::StatusOr<v1::ModelInfo> Client::CachedModelInfo() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (model_info_) return *model_info_;
  }
  return ModelInfo();
}

absl::StatusOr<grpc::health::v1::HealthCheckResponse::ServingStatus> Client::Health(const std::string& service) {
  grpc::ClientContext context;
  Prepare(&context);
  grpc::health::v1::HealthCheckRequest request;
  request.set_service(service);
  grpc::health::v1::HealthCheckResponse response;
  grpc::Status status = health_->Check(&context, request, &response);
  if (!status.ok()) return FromGrpcStatus(status);
  return response.status();
}

absl::StatusOr<v1::StyleInfo> Client::Register(const v1::RegisterStyleRequest& request, const std::string& file) {
  grpc::ClientContext context;
  Prepare(&context);
  v1::StyleInfo info;
  grpc::Status status = stub_->RegisterStyle(&context, request, &info);
  if (!status.ok()) return FromGrpcStatus(status);
  std::lock_guard<std::mutex> lock(mutex_);
  registered_[info.style_id()] = request;
  if (!file.empty()) file_ids_[file] = info.style_id();
  return info;
}

absl::StatusOr<v1::StyleInfo> Client::RegisterStyleFile(const std::string& path, const std::string& name,
                                                        const RigOptions& rig) {
  auto text = ReadWholeFile(path);
  if (!text.ok()) return text.status();
  v1::RegisterStyleRequest request;
  request.set_bvh_text(std::move(*text));
  request.set_name(name.empty() ? std::filesystem::path(path).stem().string() : name);
  *request.mutable_rig() = RigOptionsToProto(rig);
  return Register(request, path);
}

absl::StatusOr<v1::StyleInfo> Client::RegisterStyleText(const std::string& bvh_text, const std::string& name,
                                                        const RigOptions& rig) {
  v1::RegisterStyleRequest request;
  request.set_bvh_text(bvh_text);
  request.set_name(name);
  *request.mutable_rig() = RigOptionsToProto(rig);
  return Register(request, "");
}

absl::StatusOr<std::vector<v1::StyleInfo>> Client::ListStyles() {
  grpc::ClientContext context;
  Prepare(&context);
  v1::ListStylesResponse response;
  grpc::Status status = stub_->ListStyles(&context, v1::ListStylesRequest(), &response);
  if (!status.ok()) return FromGrpcStatus(status);
  return std::vector<v1::StyleInfo>(response.styles().begin(), response.styles().end());
}

absl::StatusOr<v1::StyleInfo> Client::GetStyle(const std::string& style_id) {
  for (int attempt = 0;; ++attempt) {
    if (attempt > 0) {
      for (int k = 1; k < attempt; ++k) RecoverNotFound(absl::NotFoundError(""), {style_id});
    }
    grpc::ClientContext context;
    Prepare(&context);
    v1::GetStyleRequest request;
    request.set_style_id(style_id);
    v1::StyleInfo info;
    absl::Status status = FromGrpcStatus(stub_->GetStyle(&context, request, &info));
    if (status.ok()) return info;
    if (attempt >= kMaxNotFoundRetries || !RecoverNotFound(status, {style_id})) return status;
  }
}

absl::StatusOr<bool> Client::DeleteStyle(const std::string& style_id) {
  grpc::ClientContext context;
  Prepare(&context);
  v1::DeleteStyleRequest request;
  request.set_style_id(style_id);
  v1::DeleteStyleResponse response;
  grpc::Status status = stub_->DeleteStyle(&context, request, &response);
  if (!status.ok()) return FromGrpcStatus(status);
  std::lock_guard<std::mutex> lock(mutex_);
  registered_.erase(style_id);
  for (auto it = file_ids_.begin(); it != file_ids_.end();) {
    it = it->second == style_id ? file_ids_.erase(it) : std::next(it);
  }
  return response.deleted();
}

absl::StatusOr<std::string> Client::ResolveStyle(const std::string& id_or_file) {
  std::error_code error;
  if (!std::filesystem::is_regular_file(id_or_file, error)) return id_or_file;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = file_ids_.find(id_or_file);
    if (it != file_ids_.end()) return it->second;
  }
  auto info = RegisterStyleFile(id_or_file);
  if (!info.ok()) return info.status();
  return info->style_id();
}

std::shared_ptr<AsyncStylizeStream> Client::StartAsyncStream(const v1::StylizeConfig& config,
                                                             AsyncStylizeStream::Callbacks callbacks) {
  auto context = std::make_unique<grpc::ClientContext>();
  Prepare(context.get());
  std::shared_ptr<AsyncStylizeStream> stream(
      new AsyncStylizeStream(std::move(context), std::move(callbacks), async_streams_));
  async_streams_->Add(stream);
  stream->Start(stub_.get(), config, stream);
  return stream;
}

std::unique_ptr<StylizeStream> Client::OpenStream() {
  std::unique_ptr<StylizeStream> stream(new StylizeStream());
  stream->context_ = std::make_unique<grpc::ClientContext>();
  Prepare(stream->context_.get());
  stream->stream_ = stub_->Stylize(stream->context_.get());
  return stream;
}

bool Client::RecoverNotFound(const absl::Status& status, const std::vector<std::string>& style_ids) {
  if (status.code() != absl::StatusCode::kNotFound) return false;
  bool any = false;
  for (const std::string& id : style_ids) {
    v1::RegisterStyleRequest request;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = registered_.find(id);
      if (it == registered_.end()) continue;
      request = it->second;
    }
    any = Register(request, "").ok() || any;
  }
  return any;
}

absl::StatusOr<StylizeClipResult> Client::StylizeClip(const std::vector<StyleRef>& styles, const Bvh& input,
                                                      const StylizeClipOptions& options) {
  if (styles.empty()) return absl::InvalidArgumentError("StylizeClip: no style given");
  if (input.num_frames() == 0) return absl::InvalidArgumentError("StylizeClip: the input has no frames");
  auto info = CachedModelInfo();
  if (!info.ok()) return info.status();
  const double fps = info->frame_rate();
  if (!(fps > 0)) return absl::InternalError("server reports no frame rate");

  v1::StylizeConfig config;
  std::vector<std::string> ids;
  for (const StyleRef& ref : styles) {
    auto id = ResolveStyle(ref.id_or_file);
    if (!id.ok()) return id.status();
    ids.push_back(*id);
    v1::WeightedStyle* style = config.add_styles();
    style->set_style_id(*id);
    style->set_weight(ref.weight);
    style->set_parts(ref.parts.empty() && !options.parts_to.empty() ? "whole-body" : ref.parts);
    style->set_stance(StanceToProto(ref.stance));
  }
  std::vector<TimedControl> controls;
  if (!options.transition_to.empty()) {
    auto id = ResolveStyle(options.transition_to);
    if (!id.ok()) return id.status();
    ids.push_back(*id);
    TimedControl& transition = controls.emplace_back();
    transition.at = options.transition_at;
    transition.control.set_over_seconds(options.transition_over);
    transition.control.set_transition_to_style_id(*id);
  }
  if (!options.parts_to.empty()) {
    TimedControl& parts = controls.emplace_back();
    parts.at = options.parts_at;
    parts.control.set_over_seconds(options.parts_over);
    for (const std::string& p : options.parts_to) parts.control.mutable_parts()->add_parts(p);
  }
  std::stable_sort(controls.begin(), controls.end(),
                   [](const TimedControl& a, const TimedControl& b) { return a.at < b.at; });
  if (options.strength) {
    config.set_strength(*options.strength);
    config.set_has_strength(true);
  }
  config.set_rigid(options.rigid);
  config.set_low_latency(options.low_latency);
  config.set_no_foot_cleanup(!options.clean_up_feet);
  config.set_no_gesture_keeping(!options.keep_gestures);
  config.set_no_standing_keeping(!options.keep_standing);
  config.set_max_warp_seconds(options.max_warp_seconds);
  if (!SameChannelLayout(info->skeleton(), input)) *config.mutable_input_skeleton() = SkeletonProtoFromBvh(input);
  *config.mutable_input_rig() = RigOptionsToProto(options.input_rig);
  config.set_frame_format(FrameFormatToProto(options.frame_format));

  // Frames travel at the model's rate: resample the input when it has another.
  const bool resample = !SameFrameRate(1 / input.frame_time, fps);
  Bvh at_model_rate;
  const Bvh* source = &input;
  if (resample) {
    auto clip = ClipFromBvh(input);
    if (!clip.ok()) return clip.status();
    auto bvh = BvhFromClip(Resample(*clip, fps), input);
    if (!bvh.ok()) return bvh.status();
    at_model_rate = std::move(*bvh);
    source = &at_model_rate;
  }
  auto values = FrameValuesFromBvh(*source, options.frame_format);
  if (!values.ok()) return values.status();

  auto result = StylizeOnce(config, input, *values, source->num_frames(), fps, controls, options);
  bool retried = false;
  // With per-call balancing (round_robin, an L7 proxy) the registration and the retried
  // stream may land on different replicas, so later attempts register on more of them:
  // attempt k sends k registrations, which reach k consecutive replicas under round_robin.
  for (int attempt = 1; attempt <= kMaxNotFoundRetries && !result.ok(); ++attempt) {
    bool recovered = false;
    for (int k = 0; k < attempt; ++k) recovered = RecoverNotFound(result.status(), ids) || recovered;
    if (!recovered) break;
    retried = true;
    result = StylizeOnce(config, input, *values, source->num_frames(), fps, controls, options);
  }
  if (!result.ok()) return result.status();
  result->retried = retried;
  if (resample && result->output.num_frames() > 0) {
    auto clip = ClipFromBvh(result->output);
    if (!clip.ok()) return clip.status();
    auto back = BvhFromClip(Resample(*clip, 1 / input.frame_time), input);
    if (!back.ok()) return back.status();
    back->frame_time = input.frame_time;
    result->output = std::move(*back);
  }
  return result;
}

absl::StatusOr<StylizeClipResult> Client::StylizeOnce(const v1::StylizeConfig& config, const Bvh& layout,
                                                      const std::vector<double>& values, int num_frames,
                                                      double frame_rate, const std::vector<TimedControl>& controls,
                                                      const StylizeClipOptions& options) {
  const int channels = FrameCodec(layout, options.frame_format).values_per_frame();
  std::unique_ptr<StylizeStream> stream = OpenStream();
  std::vector<Clock::time_point> sent_at(num_frames);
  std::atomic<int> sent{0};

  // The writer paces (or not) the frames; this thread reads.
  std::thread writer([&] {
    if (!stream->Start(config)) return;
    const int batch = options.realtime ? 1 : std::max(1, options.frames_per_message);
    std::size_t next_control = 0;
    const Clock::time_point start = Clock::now();
    for (int first = 0; first < num_frames; first += batch) {
      const int count = std::min(batch, num_frames - first);
      // Each control before the batch holding the first frame at or past its time.
      for (; next_control < controls.size() && (first + count - 1) / frame_rate >= controls[next_control].at;
           ++next_control)
        if (!stream->Control(controls[next_control].control)) return;
      if (options.realtime) {
        std::this_thread::sleep_until(start + std::chrono::duration_cast<Clock::duration>(
                                                  std::chrono::duration<double>(first / frame_rate)));
      }
      const Clock::time_point now = Clock::now();
      for (int i = first; i < first + count; ++i) sent_at[i] = now;
      sent.store(first + count, std::memory_order_release);
      if (!stream->Write(values.data() + static_cast<std::size_t>(first) * channels, count, channels)) return;
    }
    stream->WritesDone();
  });

  StylizeClipResult result;
  std::vector<double> out_values;
  v1::StylizeResponse response;
  absl::Status local;
  while (stream->Read(&response)) {
    const Clock::time_point now = Clock::now();
    if (response.has_started()) {
      result.lookahead_frames = response.started().lookahead_frames();
      result.model_id = response.started().model_id();
    }
    for (const v1::OutputFrame& frame : response.frames()) {
      if (frame.values_size() != channels) {
        local = absl::InternalError(absl::StrCat("output frame ", frame.index(), ": expected ", channels, " values in ",
                                                 FrameFormatName(options.frame_format), ", got ", frame.values_size()));
        stream->Cancel();
        break;
      }
      out_values.insert(out_values.end(), frame.values().begin(), frame.values().end());
      result.source_times.push_back(frame.source_time());
      const int available = sent.load(std::memory_order_acquire);
      // The input frame that released this output (the half-close: the last one sent).
      int depends = frame.released_by_frame() >= 0 ? static_cast<int>(frame.released_by_frame()) : available - 1;
      depends = std::clamp(depends, 0, std::max(0, std::min(num_frames, available) - 1));
      result.latency_ms.push_back(available > 0 ? Milliseconds(now - sent_at[depends]) : 0);
    }
    if (!local.ok()) break;
  }
  writer.join();
  absl::Status status = stream->Finish();
  if (!local.ok()) return local;
  if (!status.ok()) return status;
  auto bvh = BvhFromFrameValues(layout, out_values, static_cast<int>(result.source_times.size()), 1 / frame_rate,
                                options.frame_format);
  if (!bvh.ok()) return bvh.status();
  result.output = std::move(*bvh);
  return result;
}

}  // namespace motionstyle
