// libFuzzer target for the request path: bytes become RegisterStyle calls and Stylize
// streams sent to a real StyleServer in this process through gRPC's in-process transport,
// so they take the path a request from the network takes: authorisation, validation, frame
// decoding, rig mapping, control handling and the stream engine, on the bundled model. Any
// input must end in a status, never a crash, a sanitizer report or a hang.
//
// The first byte picks a mode:
//   0  protobuf: the rest is records [2-byte length][bytes]; the first is parsed as a
//      RegisterStyleRequest, the others as the StylizeRequests of one stream
//   1  a structured stream: a config (styles, weights, strength, flags, a skeleton that may
//      be altered, rig options, the frame format) and messages (frames of a real walk, in
//      the config's format or not, with values replaced, counts that lie, controls, a second
//      config, empty ones) built from the bytes, so the fuzzer gets past parsing into the
//      engine
//   2  a structured registration: frames or BVH text of a real walk, altered
//
// Build and run (as .ci/run does; -rss_limit_mb bounds memory):
//   CC=clang-14 CXX=clang++-14 cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo \
//       -DMOTIONSTYLE_FUZZ=ON -DMOTIONSTYLE_BUILD_TESTS=OFF -DMOTIONSTYLE_BUILD_BENCH=OFF
//   cmake --build build-fuzz -j2 --target request_fuzz
//   mkdir -p build-fuzz/request-corpus && cp server/fuzz/corpus/* build-fuzz/request-corpus/
//   build-fuzz/server/request_fuzz -max_total_time=60 -len_control=0 -max_len=4096 -rss_limit_mb=2048 \
//       build-fuzz/request-corpus
// server/fuzz/corpus/ keeps the inputs of what it found (each fixed, each with a test).
#include <fuzzer/FuzzedDataProvider.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <google/protobuf/stubs/logging.h>
#include <grpcpp/grpcpp.h>

#include "logging.h"
#include "motionstyle/bvh.h"
#include "motionstyle/feature_layout.h"
#include "motionstyle/frame_format.h"
#include "motionstyle/model_rig.h"
#include "motionstyle/v1/style_service.grpc.pb.h"
#include "server.h"
#include "skeleton_wire.h"

namespace {

using namespace motionstyle;

// A clip's frames as flat values in one frame format.
struct WireWalk {
  std::vector<double> values;
  int per_frame = 0;
  int frames = 0;
};

// The server, a stub on its in-process channel, two registered styles and a real walk in
// the default channel layout; made once per process.
struct Fixture {
  std::unique_ptr<server::StyleServer> server;
  std::unique_ptr<v1::StyleService::Stub> stub;
  std::vector<std::string> style_ids;
  Bvh walk;           // the default layout
  std::string walk_text;
  WireWalk channels, quaternions;  // the walk's frames in each format
};

// The fixture cannot be made: say why and stop (not a finding of the fuzzer).
[[noreturn]] void Die(const absl::Status& status) {
  std::fprintf(stderr, "request_fuzz: cannot set up: %s\n", status.ToString().c_str());
  std::abort();
}

Bvh Example(const char* name) {
  auto bvh = ReadBvhFile(std::string(MOTIONSTYLE_SOURCE_DIR "/examples/") + name);
  if (!bvh.ok()) Die(bvh.status());
  return *std::move(bvh);
}

Fixture& TheFixture() {
  static Fixture* fixture = [] {
    auto* f = new Fixture;
    // One log line per RPC would drown the fuzzer's output; MOTIONSTYLE_FUZZ_LOG=1 keeps them,
    // to see what one input does.
    if (std::getenv("MOTIONSTYLE_FUZZ_LOG") == nullptr) spdlog::set_level(spdlog::level::off);
    google::protobuf::SetLogHandler(nullptr);  // and protobuf's per refused string
    server::ServerConfig config;
    config.listen = "127.0.0.1:0";
    config.model_path = DefaultModelPath();
    config.cache_bytes = std::size_t{64} << 20;
    config.service.max_frames_per_message = 256;
    config.service.max_style_frames = 600;
    config.service.stream_idle_seconds = 0;  // the fuzzer's own -timeout finds a stuck stream
    auto started = server::StyleServer::Start(config);
    if (!started.ok()) Die(started.status());
    f->server = *std::move(started);
    f->stub = v1::StyleService::NewStub(std::getenv("MOTIONSTYLE_FUZZ_TCP") != nullptr
                                            ? grpc::CreateChannel(f->server->address(), grpc::InsecureChannelCredentials())
                                            : f->server->InProcessChannel());
    const Bvh layout = DefaultChannelLayout(f->server->model().layout);
    for (const char* name : {"dataset-2_walk_active_001.bvh", "dataset-2_walk_elderly_009.bvh"}) {
      v1::RegisterStyleRequest request;
      request.set_bvh_text(FormatBvh(Example(name)));
      v1::StyleInfo info;
      grpc::ClientContext context;
      if (grpc::Status s = f->stub->RegisterStyle(&context, request, &info); !s.ok())
        Die(absl::InternalError(s.error_message()));
      f->style_ids.push_back(info.style_id());
    }
    // The walk on the model's skeleton in the default layout, 120 frames.
    Bvh walk = Example("dataset-2_walk_normal_001.bvh");
    walk.motion.conservativeResize(120, walk.motion.cols());
    f->walk_text = FormatBvh(walk);
    auto clip = ClipFromBvh(walk);
    if (!clip.ok()) Die(clip.status());
    auto canonical = CanonicalClip(f->server->model(), *clip);  // as the server makes frames
    if (!canonical.ok()) Die(canonical.status());
    // The default layout carries positions on the root chain only; the capture's other
    // joints move by float noise (5e-6 cm) from their offsets.
    for (int j = 0; j < canonical->num_joints(); ++j) {
      const auto& channels = layout.joints[static_cast<std::size_t>(j)].channels;
      if (std::find(channels.begin(), channels.end(), Channel::kXposition) != channels.end()) continue;
      for (int frame = 0; frame < canonical->num_frames; ++frame)
        canonical->translation(frame, j) = canonical->skeleton.offsets[static_cast<std::size_t>(j)];
    }
    auto in_layout = BvhFromClip(*canonical, layout);
    if (!in_layout.ok()) Die(in_layout.status());
    f->walk = *std::move(in_layout);
    for (FrameFormat format : {FrameFormat::kChannels, FrameFormat::kQuaternions}) {
      FrameCodec codec(f->walk, format);
      WireWalk& wire = format == FrameFormat::kChannels ? f->channels : f->quaternions;
      wire.per_frame = codec.values_per_frame();
      wire.frames = canonical->num_frames;
      wire.values.resize(static_cast<std::size_t>(wire.frames) * wire.per_frame);
      for (int frame = 0; frame < wire.frames; ++frame)
        if (absl::Status s = codec.Encode(&canonical->rotation(frame, 0), &canonical->translation(frame, 0),
                                          canonical->skeleton.offsets.data(), frame,
                                          &wire.values[static_cast<std::size_t>(frame) * wire.per_frame]);
            !s.ok())
          Die(s);
    }
    return f;
  }();
  return *fixture;
}

// Up to `max` printable ASCII characters: a string field with invalid UTF-8 does not even
// serialise (protobuf refuses it on both sides), so it would reach nothing of ours.
std::string SomeText(FuzzedDataProvider& data, std::size_t max) {
  std::string text = data.ConsumeRandomLengthString(max);
  for (char& c : text) c = static_cast<char>(' ' + static_cast<unsigned char>(c) % 95);
  return text;
}

double SomeDouble(FuzzedDataProvider& data) {
  switch (data.ConsumeIntegralInRange<int>(0, 7)) {
    case 0: return std::numeric_limits<double>::quiet_NaN();
    case 1: return std::numeric_limits<double>::infinity();
    case 2: return -1;
    case 3: return 0;
    case 4: return 1;
    case 5: return 1e300;
    case 6: return data.ConsumeFloatingPointInRange<double>(-10, 10);
    default: return data.ConsumeFloatingPoint<double>();
  }
}

std::string SomeStyleId(FuzzedDataProvider& data, const Fixture& f) {
  const int pick = data.ConsumeIntegralInRange<int>(0, 3);
  if (pick < 2) return f.style_ids[static_cast<std::size_t>(pick)];
  if (pick == 2) return "sty_0000000000000000";
  return SomeText(data, 24);
}

void FillRig(FuzzedDataProvider& data, v1::RigOptions* rig) {
  if (data.ConsumeBool()) rig->set_units(data.ConsumeBool() ? "m" : SomeText(data, 4));
  if (data.ConsumeBool()) rig->set_up(data.ConsumeBool() ? "z" : SomeText(data, 3));
  for (int i = data.ConsumeIntegralInRange<int>(0, 2); i > 0; --i)
    (*rig->mutable_roles())[SomeText(data, 12)] = SomeText(data, 12);
}

// `count` frames of the walk from `first` (wrapping), some values replaced, the count
// sometimes not what the values say.
v1::Frames SomeFrames(FuzzedDataProvider& data, const WireWalk& walk, int first, int count) {
  v1::Frames frames;
  frames.set_count(count);
  for (int i = 0; i < count; ++i) {
    const double* row = &walk.values[static_cast<std::size_t>((first + i) % walk.frames) * walk.per_frame];
    frames.mutable_values()->Add(row, row + walk.per_frame);
  }
  for (int k = data.ConsumeIntegralInRange<int>(0, 4); k > 0 && frames.values_size() > 0; --k)
    frames.set_values(data.ConsumeIntegralInRange<int>(0, frames.values_size() - 1), SomeDouble(data));
  if (data.ConsumeIntegralInRange<int>(0, 7) == 0) frames.set_count(data.ConsumeIntegralInRange<int>(-2, 300));
  if (data.ConsumeIntegralInRange<int>(0, 7) == 0 && frames.values_size() > 0) frames.mutable_values()->RemoveLast();
  return frames;
}

v1::StylizeConfig SomeConfig(FuzzedDataProvider& data, const Fixture& f) {
  v1::StylizeConfig config;
  for (int i = data.ConsumeIntegralInRange<int>(0, 3); i > 0; --i) {
    v1::WeightedStyle* style = config.add_styles();
    style->set_style_id(SomeStyleId(data, f));
    if (data.ConsumeBool()) style->set_weight(SomeDouble(data));
  }
  if (data.ConsumeBool()) config.set_strength(SomeDouble(data));
  config.set_has_strength(data.ConsumeBool());
  config.set_rigid(data.ConsumeBool());
  config.set_low_latency(data.ConsumeBool());
  config.set_no_foot_cleanup(data.ConsumeBool());
  config.set_no_gesture_keeping(data.ConsumeBool());
  config.set_no_standing_keeping(data.ConsumeBool());
  if (data.ConsumeBool()) config.set_max_warp_seconds(SomeDouble(data));
  if (data.ConsumeIntegralInRange<int>(0, 3) == 0) config.set_source_statistics_style_id(SomeStyleId(data, f));
  switch (data.ConsumeIntegralInRange<int>(0, 7)) {
    case 0: case 1: config.set_frame_format(v1::FRAME_FORMAT_QUATERNIONS); break;
    case 2: config.set_frame_format(static_cast<v1::FrameFormat>(data.ConsumeIntegral<int>())); break;
    default: break;
  }
  if (data.ConsumeIntegralInRange<int>(0, 2) == 0) {
    // The model's own skeleton, renamed (another rig to retarget) or altered.
    v1::Skeleton* skeleton = config.mutable_input_skeleton();
    *skeleton = SkeletonProtoFromBvh(f.walk);
    if (data.ConsumeBool())
      for (v1::Joint& joint : *skeleton->mutable_joints()) joint.set_name("mixamorig:" + joint.name());
    for (int k = data.ConsumeIntegralInRange<int>(0, 3); k > 0 && skeleton->joints_size() > 0; --k) {
      v1::Joint* joint = skeleton->mutable_joints(data.ConsumeIntegralInRange<int>(0, skeleton->joints_size() - 1));
      switch (data.ConsumeIntegralInRange<int>(0, 4)) {
        case 0: joint->set_parent(data.ConsumeIntegralInRange<int>(-3, 40)); break;
        case 1: joint->set_name(SomeText(data, 16)); break;
        case 2: if (joint->offset_size() > 0) joint->set_offset(0, SomeDouble(data)); break;
        case 3: joint->add_channels(SomeText(data, 10)); break;
        default: joint->clear_channels();
      }
    }
    if (data.ConsumeBool()) FillRig(data, config.mutable_input_rig());
  }
  return config;
}

// Sends `requests` on one stream (a reader thread drains the replies) and waits for its end.
void RunStream(const Fixture& f, const std::vector<v1::StylizeRequest>& requests, bool cancel) {
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
  auto stream = f.stub->Stylize(&context);
  std::thread reader([&] {
    v1::StylizeResponse response;
    while (stream->Read(&response)) {
    }
  });
  const bool log = std::getenv("MOTIONSTYLE_FUZZ_LOG") != nullptr;
  for (const v1::StylizeRequest& request : requests) {
    if (log)
      std::fprintf(stderr, "request_fuzz: writing %zu bytes: %s\n", request.ByteSizeLong(),
                   request.ShortDebugString().substr(0, 300).c_str());
    if (!stream->Write(request)) break;
  }
  if (cancel) context.TryCancel();
  stream->WritesDone();
  reader.join();
  stream->Finish();
}

void FuzzProtobuf(FuzzedDataProvider& data, const Fixture& f) {
  const auto record = [&] {
    const std::size_t length = data.ConsumeIntegral<std::uint16_t>();
    return data.ConsumeBytesAsString(length);
  };
  v1::RegisterStyleRequest registration;
  if (registration.ParseFromString(record())) {
    grpc::ClientContext context;
    v1::StyleInfo info;
    f.stub->RegisterStyle(&context, registration, &info);
  }
  std::vector<v1::StylizeRequest> requests;
  while (data.remaining_bytes() > 0 && requests.size() < 16) {
    v1::StylizeRequest request;
    if (request.ParseFromString(record())) requests.push_back(std::move(request));
  }
  if (!requests.empty()) RunStream(f, requests, false);
}

void FuzzStream(FuzzedDataProvider& data, const Fixture& f) {
  std::vector<v1::StylizeRequest> requests(1);
  *requests[0].mutable_config() = SomeConfig(data, f);
  int frame = 0;
  for (int m = data.ConsumeIntegralInRange<int>(0, 16); m > 0; --m) {
    v1::StylizeRequest request;
    switch (data.ConsumeIntegralInRange<int>(0, 9)) {
      case 0: case 1: case 2: case 3: case 4: {
        const int count = data.ConsumeIntegralInRange<int>(0, 24);
        // Mostly in the config's format, sometimes in the other.
        const bool quaternions = (requests[0].config().frame_format() == v1::FRAME_FORMAT_QUATERNIONS) !=
                                 (data.ConsumeIntegralInRange<int>(0, 7) == 0);
        *request.mutable_frames() = SomeFrames(data, quaternions ? f.quaternions : f.channels, frame, count);
        frame += count;
        break;
      }
      case 5: request.mutable_control()->set_strength(SomeDouble(data)); break;
      case 6:
        for (int w = data.ConsumeIntegralInRange<int>(0, 4); w > 0; --w)
          request.mutable_control()->mutable_weights()->add_weights(SomeDouble(data));
        break;
      case 7: request.mutable_control()->set_transition_to_style_id(SomeStyleId(data, f)); break;
      case 8: *request.mutable_config() = SomeConfig(data, f); break;
      default: break;  // empty
    }
    if (request.has_control() && data.ConsumeBool()) request.mutable_control()->set_over_seconds(SomeDouble(data));
    requests.push_back(std::move(request));
  }
  RunStream(f, requests, data.ConsumeIntegralInRange<int>(0, 7) == 0);
}

void FuzzRegistration(FuzzedDataProvider& data, const Fixture& f) {
  v1::RegisterStyleRequest request;
  if (data.ConsumeBool()) {
    const int count = data.ConsumeIntegralInRange<int>(0, 120);
    *request.mutable_frames() = SomeFrames(data, f.channels, data.ConsumeIntegralInRange<int>(0, 119), count);
  } else {
    std::string text = f.walk_text;
    for (int k = data.ConsumeIntegralInRange<int>(0, 6); k > 0; --k) {
      const std::size_t at = data.ConsumeIntegralInRange<std::size_t>(0, text.size() - 1);
      switch (data.ConsumeIntegralInRange<int>(0, 3)) {
        case 0: text.resize(at); break;
        case 1: text[at] = static_cast<char>(data.ConsumeBool() ? '\n' : ' ' + data.ConsumeIntegralInRange<int>(0, 94)); break;
        case 2: text.insert(at, SomeText(data, 12)); break;
        default: text.erase(at, data.ConsumeIntegralInRange<std::size_t>(0, 64));
      }
      if (text.empty()) text = " ";
    }
    request.set_bvh_text(text);
  }
  request.set_name(SomeText(data, 16));
  if (data.ConsumeBool()) FillRig(data, request.mutable_rig());
  grpc::ClientContext context;
  v1::StyleInfo info;
  f.stub->RegisterStyle(&context, request, &info);
}

}  // namespace

// LeakSanitizer's exit check runs while the fixture's server is still up (it is made once and
// never shut down, so that every input meets a warm server). A long run makes gRPC's sync
// thread pool grow and shrink, and at exit it reports the pool's finished worker threads
// (ThreadManager::MainWorkLoop, grpc_core::Thread: 176 bytes after a 30-minute run), which
// gRPC frees only when the server shuts down. Those two are gRPC's, not a request's: any other
// leak is still reported.
extern "C" const char* __lsan_default_suppressions() {
  return "leak:grpc::ThreadManager::MainWorkLoop\n"
         "leak:grpc_core::Thread::Thread\n";
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* bytes, std::size_t size) {
  const Fixture& f = TheFixture();
  FuzzedDataProvider data(bytes, size);
  switch (data.ConsumeIntegralInRange<int>(0, 2)) {
    case 0: FuzzProtobuf(data, f); break;
    case 1: FuzzStream(data, f); break;
    default: FuzzRegistration(data, f);
  }
  return 0;
}
