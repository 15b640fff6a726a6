// motionstyle::Client: the C++ way to use a motionstyle server (proto/motionstyle/v1).
//
//   auto client = motionstyle::Client::Connect("localhost:50051", {});
//   auto walk = motionstyle::ReadBvhFile("walk.bvh");
//   auto result = (*client)->StylizeClip({{"proud.bvh", 1.0}}, *walk, {});
//   motionstyle::WriteBvhFile(result->output, "proud_walk.bvh");
//
// Every call returns an absl::Status(Or) whose code and message are the server's (a gRPC
// status code maps to the absl::StatusCode of the same number), or the client's own for a
// local problem (a file that cannot be read, a malformed BVH).
//
// Replicas share nothing: the client remembers the file or text it registered for every
// style id; when a server answers NOT_FOUND for such an id (a replica that never saw it,
// or one restarted with an empty store) the client registers it there again and retries
// (up to kMaxNotFoundRetries times: with per-call balancing the registration and the retry
// can land on different replicas, so attempt k registers k times, reaching k consecutive
// replicas under round_robin). This applies to GetStyle and to StylizeClip; a caller driving
// a StylizeStream itself calls RecoverNotFound() with the stream's final status and opens a
// new stream.
//
// Retries: when a server is not there for a moment (restarting, a connection broken),
// gRPC retries every call that failed UNAVAILABLE before the server answered it, 5 attempts with
// exponential backoff (waits of 0.5, 1, 2 and 4 s, +-20 %: 7.5 s in all), and the channel
// reconnects by itself. A stream that fails after its first reply (the server killed
// mid-stream) ends UNAVAILABLE: its caller opens a new stream on the same Client and sends
// the config again; the new stream starts afresh (its first output comes after the
// lookahead), so a game resumes from its current frame. Other codes are not retried
// (RESOURCE_EXHAUSTED is a limit: back off or go to another replica).
// A Client is thread-safe: many threads may run calls and streams on one Client.
#pragma once

#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <grpcpp/grpcpp.h>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "motionstyle/async_stylize_stream.h"
#include "motionstyle/bvh.h"
#include "motionstyle/frame_format.h"
#include "motionstyle/rig.h"
#include "motionstyle/stylizer.h"
#include "motionstyle/v1/style_service.grpc.pb.h"

namespace motionstyle {

// Retries after re-registering on NOT_FOUND (see above).
inline constexpr int kMaxNotFoundRetries = 3;

// absl::Status with the gRPC status' code and message (OK gives OkStatus()).
absl::Status FromGrpcStatus(const grpc::Status& status);

struct ClientOptions {
  // PEM file of the root certificate(s) that signed the server's: when set the channel uses
  // TLS, otherwise plaintext.
  std::string tls_root_cert_file;
  // Sent as "authorization: Bearer <token>" on every call when not empty (also over
  // plaintext, for a server behind a TLS-terminating proxy).
  std::string bearer_token;
  // Deadline of every call, streams included, in seconds from its start; 0: none.
  double deadline_seconds = 0;
  // gRPC load-balancing policy ("round_robin" over a headless Service's addresses with a
  // "dns:///host:port" target); empty: gRPC's default (pick_first).
  std::string load_balancing_policy;
};

using Clock = std::chrono::steady_clock;

// One Stylize stream, a thin wrapper over the bidirectional gRPC stream. Start() once, then
// Write()/Control() from one thread while another (or the same, between writes) calls
// Read(); WritesDone() half-closes (the server flushes the tail), Read() returns false after
// the last output, then Finish() gives the stream's status. Destroying an unfinished stream
// cancels it.
class StylizeStream {
 public:
  ~StylizeStream();
  StylizeStream(const StylizeStream&) = delete;
  StylizeStream& operator=(const StylizeStream&) = delete;

  // Sends the config (first message). False when the stream is already broken (see Finish).
  bool Start(const v1::StylizeConfig& config);
  // Sends `count` frames of channel values (count * channels values, frame-major).
  bool Write(const double* values, int count, int channels);
  bool Write(const v1::Frames& frames);
  // Mid-stream changes, ramped over `over_seconds` of source time (0: at once).
  bool SetStrength(double strength, double over_seconds = 0);
  bool SetWeights(const std::vector<double>& weights, double over_seconds = 0);
  // New body parts, one per style (Control.parts; the stream's config must have given parts).
  bool SetParts(const std::vector<std::string>& parts, double over_seconds = 0);
  bool TransitionTo(const std::string& style_id, double over_seconds);
  bool Control(const v1::Control& control);
  // Half-close: no more requests.
  bool WritesDone();
  // The next response (Started and/or output frames). False at the end of the stream.
  bool Read(v1::StylizeResponse* response);
  // Cancels the call (the server stops its work); Finish then gives CANCELLED.
  void Cancel();
  // Waits for the end of the stream (call after Read returned false) and gives its status.
  absl::Status Finish();

 private:
  friend class Client;
  StylizeStream() = default;
  std::unique_ptr<grpc::ClientContext> context_;
  std::unique_ptr<grpc::ClientReaderWriter<v1::StylizeRequest, v1::StylizeResponse>> stream_;
  bool finished_ = false;
};

// A style for StylizeClip: a registered id ("sty_...") or a BVH file to register first.
struct StyleRef {
  StyleRef() = default;
  StyleRef(std::string id_or_file, double weight = 1, std::string parts = "", Stance stance = Stance::kAny)
      : id_or_file(std::move(id_or_file)), weight(weight), parts(std::move(parts)), stance(stance) {}

  std::string id_or_file;
  double weight = 1;
  std::string parts;  // body parts (WeightedStyle.parts: "lower-body", "legs,arms"); "": the whole body
  // The source frames it is for (WeightedStyle.stance): a style's walk as kStepping beside a
  // standing take of it as kStanding.
  Stance stance = Stance::kAny;
};

struct StylizeClipOptions {
  std::optional<double> strength;    // unset: the server's default (1)
  bool rigid = false;
  bool low_latency = false;
  bool clean_up_feet = true;         // false: the server leaves the feet alone (no_foot_cleanup)
  bool keep_gestures = true;         // false: the style takes the arms everywhere (no_gesture_keeping)
  bool keep_standing = true;         // false: the style's legs step everywhere (no_standing_keeping)
  double max_warp_seconds = 0;       // 0: the server's default
  // Optional transition to another style (id or file) starting at `transition_at` seconds
  // of the input, ramped over `transition_over` seconds.
  std::string transition_to;
  double transition_at = 0;
  double transition_over = 1;
  // Optional live change of the styles' body parts (Control.parts: one per style of the
  // stream, those of `styles` then the transition's) starting at `parts_at` seconds of the
  // input, ramped over `parts_over` seconds, e.g. from "upper-body" to "whole-body". A live
  // change needs a stream opened with parts, so with `parts_to` set a style given no parts is
  // sent as "whole-body".
  std::vector<std::string> parts_to;
  double parts_at = 0;
  double parts_over = 1;
  // Send one frame per message at the input's frame rate (as a game would) instead of as
  // fast as possible in messages of `frames_per_message` frames.
  bool realtime = false;
  int frames_per_message = 8;
  // The values' format on the wire (StylizeConfig.frame_format). The result is the same BVH
  // either way; kQuaternions moves the Euler conversion from the server to this client.
  FrameFormat frame_format = FrameFormat::kChannels;
  // How the server finds the input's humanoid roles when it is not on the model's skeleton
  // (a rig map, units, up axis; the defaults detect them). The output is on the input's rig.
  RigOptions input_rig;
};

struct StylizeClipResult {
  Bvh output;                        // the input's hierarchy and channels, the model's rate
  std::vector<double> source_times;  // per output frame, seconds of input it shows
  // Per output frame: milliseconds from sending the last input frame it depends on (its
  // source frame plus the lookahead) to receiving it.
  std::vector<double> latency_ms;
  int lookahead_frames = 0;          // from the stream's Started message
  std::string model_id;
  bool retried = false;              // a NOT_FOUND was answered by re-registering
};

class Client {
 public:
  // A client for `target` ("host:port", "dns:///name:port", "unix:/path"). Fails only on
  // local problems (an unreadable certificate file); the connection itself is made lazily.
  static absl::StatusOr<std::unique_ptr<Client>> Connect(const std::string& target,
                                                         const ClientOptions& options = {});
  // Cancels the async streams still running and waits for their on_done (async_stylize_stream.h).
  ~Client();

  absl::StatusOr<v1::ModelInfo> ModelInfo();
  // grpc.health.v1 Check for `service` ("" is the whole server).
  absl::StatusOr<grpc::health::v1::HealthCheckResponse::ServingStatus> Health(
      const std::string& service = "");

  // Registers a BVH file (read here, sent as text) / BVH text; remembers it for re-registration.
  // The clip may be on any humanoid rig (`rig` says how to find its roles when the naming
  // conventions do not); the server retargets it onto the model's skeleton.
  absl::StatusOr<v1::StyleInfo> RegisterStyleFile(const std::string& path, const std::string& name = "",
                                                  const RigOptions& rig = {});
  absl::StatusOr<v1::StyleInfo> RegisterStyleText(const std::string& bvh_text, const std::string& name = "",
                                                  const RigOptions& rig = {});
  absl::StatusOr<std::vector<v1::StyleInfo>> ListStyles();
  // Re-registers and retries (up to kMaxNotFoundRetries times) on NOT_FOUND for a style this
  // client registered.
  absl::StatusOr<v1::StyleInfo> GetStyle(const std::string& style_id);
  // True when the server had the style. The client forgets the style's source.
  absl::StatusOr<bool> DeleteStyle(const std::string& style_id);

  // The id for a StyleRef-like string: an existing file is registered (once per Client;
  // a later call returns the remembered id), anything else is taken as an id.
  absl::StatusOr<std::string> ResolveStyle(const std::string& id_or_file);

  // A new, not yet started stream with this client's deadline and token.
  std::unique_ptr<StylizeStream> OpenStream();
  // A started stream on gRPC's callback API (async_stylize_stream.h), `config` sent first.
  std::shared_ptr<AsyncStylizeStream> StartAsyncStream(const v1::StylizeConfig& config,
                                                       AsyncStylizeStream::Callbacks callbacks);

  // When `status` is NOT_FOUND, registers again every style among `style_ids` this client
  // registered before. True when at least one was re-registered (then retry the stream).
  bool RecoverNotFound(const absl::Status& status, const std::vector<std::string>& style_ids);

  // Streams the whole clip `input` (resampled to the model's frame rate when it has another)
  // with the weighted styles (files registered first), optionally paced in real time, and
  // collects the output in the input's layout. One retry after re-registering on NOT_FOUND.
  absl::StatusOr<StylizeClipResult> StylizeClip(const std::vector<StyleRef>& styles, const Bvh& input,
                                                const StylizeClipOptions& options = {});

  // The cached ModelInfo (fetched on first use).
  absl::StatusOr<v1::ModelInfo> CachedModelInfo();

 private:
  Client(std::shared_ptr<grpc::Channel> channel, ClientOptions options);
  void Prepare(grpc::ClientContext* context) const;
  // A control and the input time (seconds) from which it applies: sent before the first
  // message holding a frame at or past that time.
  struct TimedControl {
    double at = 0;
    v1::Control control;
  };
  // `values`: num_frames frames in options.frame_format on `layout`.
  absl::StatusOr<StylizeClipResult> StylizeOnce(const v1::StylizeConfig& config, const Bvh& layout,
                                                const std::vector<double>& values, int num_frames,
                                                double frame_rate, const std::vector<TimedControl>& controls,
                                                const StylizeClipOptions& options);
  absl::StatusOr<v1::StyleInfo> Register(const v1::RegisterStyleRequest& request, const std::string& file);

  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::StyleService::Stub> stub_;
  std::unique_ptr<grpc::health::v1::Health::Stub> health_;
  ClientOptions options_;
  std::mutex mutex_;
  std::map<std::string, v1::RegisterStyleRequest> registered_;  // style id -> how it was made
  std::map<std::string, std::string> file_ids_;                 // file path -> style id
  std::optional<v1::ModelInfo> model_info_;
  std::shared_ptr<AsyncStreamSet> async_streams_ = std::make_shared<AsyncStreamSet>();
};

}  // namespace motionstyle
