#include "server_fixture.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <stdexcept>

#include "motionstyle/feature_layout.h"

namespace motionstyle::testing {

const std::shared_ptr<const Model>& DefaultModelShared() {
  static const std::shared_ptr<const Model> model = [] {
    auto loaded = LoadModel(DefaultModelPath());
    if (!loaded.ok()) throw std::runtime_error(std::string(loaded.status().message()));
    return std::make_shared<const Model>(*std::move(loaded));
  }();
  return model;
}

TempDir::TempDir(const std::string& tag) {
  static std::atomic<int> counter{0};
  path_ = (std::filesystem::temp_directory_path() /
           ("motionstyle-" + tag + "-" + std::to_string(::getpid()) + "-" + std::to_string(counter++)))
              .string();
  std::filesystem::remove_all(path_);
  std::filesystem::create_directories(path_);
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

std::unique_ptr<TestServer> TestServer::Start(server::ServerConfig config) {
  config.listen = "127.0.0.1:0";
  if (config.model == nullptr && config.model_path.empty()) config.model = DefaultModelShared();
  auto started = server::StyleServer::Start(config);
  if (!started.ok()) {
    ADD_FAILURE() << "server did not start: " << started.status();
    return nullptr;
  }
  auto test = std::make_unique<TestServer>();
  test->server_ = *std::move(started);
  test->channel_ = grpc::CreateChannel(test->server_->address(), grpc::InsecureChannelCredentials());
  return test;
}

void TestServer::Stop() {
  if (server_ == nullptr) return;
  server_->Shutdown(absl::ZeroDuration());
  server_->Wait();
  server_.reset();
}

Clip SwingClip(const Model& model, int frames, double cadence, double amplitude, double speed) {
  const FeatureLayout& layout = model.layout;
  const double rate = layout.frame_rate;
  Clip clip = RestClip(layout.skeleton, frames, rate);
  const int pelvis = layout.trajectory_joint;
  for (int f = 0; f < frames; ++f) {
    const double t = f / rate;
    // A gait cycle is two steps.
    const double phase = M_PI * cadence * t;
    for (std::size_t k = 0; k < layout.rotating_joints.size(); ++k) {
      const int j = layout.rotating_joints[k];
      const std::string& name = layout.skeleton.names[j];
      double swing = 0;
      if (name.find("Leg") != std::string::npos || name.find("Foot") != std::string::npos) swing = std::sin(phase);
      if (name.find("Arm") != std::string::npos) swing = -0.6 * std::sin(phase);
      if (name.find("Spine") != std::string::npos || name.find("Chest") != std::string::npos)
        swing = 0.2 * std::sin(2 * phase);
      if (name.find("_R") != std::string::npos) swing = -swing;
      clip.rotation(f, j) = layout.reference[k] * QuatFromAxisAngle(Vec3::UnitX(), amplitude * swing);
    }
    clip.translation(f, pelvis) = layout.skeleton.offsets[pelvis] + Vec3(0, 2 * std::sin(2 * phase), speed * t);
  }
  return clip;
}

Bvh ToBvh(const Clip& clip) {
  static const Bvh layout = DefaultChannelLayout(DefaultModelShared()->layout);
  auto bvh = BvhFromClip(clip, layout);
  if (!bvh.ok()) ADD_FAILURE() << bvh.status();
  return bvh.ok() ? *std::move(bvh) : Bvh();
}

}  // namespace motionstyle::testing
