// A real motionstyle server on 127.0.0.1 and an ephemeral port, started in-process, for
// the service's tests, plus clips on the default model's skeleton that need no real data.
#pragma once

#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>

#include "motionstyle/bvh.h"
#include "motionstyle/clip.h"
#include "motionstyle/model.h"
#include "motionstyle/v1/style_service.grpc.pb.h"
#include "server.h"

namespace motionstyle::testing {

// The bundled default model (DefaultModelPath()), loaded once per process.
const std::shared_ptr<const Model>& DefaultModelShared();

// A fresh directory under the system's temporary directory, unique per process and call,
// removed with everything in it when this goes away (parallel ctest runs never share one).
class TempDir {
 public:
  explicit TempDir(const std::string& tag);
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// A server started with `config` (listen, model defaulted to 127.0.0.1:0 and the shared
// default model) and a channel to it. Fails the test (ADD_FAILURE) and returns null when it
// cannot start.
class TestServer {
 public:
  static std::unique_ptr<TestServer> Start(server::ServerConfig config = {});

  server::StyleServer& server() { return *server_; }
  std::shared_ptr<grpc::Channel> channel() const { return channel_; }
  std::unique_ptr<v1::StyleService::Stub> Stub() const { return v1::StyleService::NewStub(channel_); }
  // Stops the server at once (running streams are cancelled).
  void Stop();

 private:
  std::unique_ptr<server::StyleServer> server_;
  std::shared_ptr<grpc::Channel> channel_;
};

// A walking-like clip on the default model's skeleton at its frame rate: every rotating
// joint at the model's reference rotation, legs, arms and spine swinging sinusoidally at
// `cadence` steps/s with `amplitude` radians, the pelvis moving forward at `speed` units/s.
Clip SwingClip(const Model& model, int frames, double cadence, double amplitude, double speed = 100);

// `clip` (on the default model's skeleton) as BVH in the model's default channel layout, as
// a client sends it; fails the test (ADD_FAILURE) when it cannot be.
Bvh ToBvh(const Clip& clip);

}  // namespace motionstyle::testing
