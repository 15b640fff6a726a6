// The model file: a safetensors file that round-trips and rejects damaged or mismatched input.
#include "motionstyle/model.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "motionstyle/synthetic_motion.h"

namespace motionstyle {
namespace {

using ::testing::HasSubstr;

std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("motionstyle_model_test_" + name)).string();
}

Model SmallModel() {
  Model m;
  auto layout = MakeFeatureLayout(SyntheticSkeleton(), 30);
  EXPECT_TRUE(layout.ok());
  m.layout = *layout;
  m.layout.reference[1] = QuatFromAxisAngle(Vec3::UnitX(), 0.3);
  AutoencoderShape shape{m.layout.pose_dim(), 8, 4, 5};
  m.weights = AutoencoderWeights::Random(shape, 7);
  m.weights.b1.setConstant(0.25f);
  m.normalisation.mean = Eigen::VectorXf::LinSpaced(shape.pose_dim, -1, 1);
  m.normalisation.scale = Eigen::VectorXf::Constant(shape.pose_dim, 0.5f);
  m.provenance = {{"data", "synthetic"}, {"command", "test"}};
  return m;
}

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

TEST(ModelFileTest, RoundTripsEveryPart) {
  const Model m = SmallModel();
  const std::string path = TempPath("roundtrip.safetensors");
  ASSERT_TRUE(SaveModel(m, path).ok()) << SaveModel(m, path);
  auto loaded = LoadModel(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->weights.w1, m.weights.w1);
  EXPECT_EQ(loaded->weights.b1, m.weights.b1);
  EXPECT_EQ(loaded->weights.w2, m.weights.w2);
  EXPECT_EQ(loaded->weights.b2, m.weights.b2);
  EXPECT_EQ(loaded->normalisation.mean, m.normalisation.mean);
  EXPECT_EQ(loaded->normalisation.scale, m.normalisation.scale);
  EXPECT_EQ(loaded->layout.skeleton.names, m.layout.skeleton.names);
  EXPECT_EQ(loaded->layout.skeleton.parents, m.layout.skeleton.parents);
  EXPECT_EQ(loaded->layout.skeleton.offsets, m.layout.skeleton.offsets);
  EXPECT_EQ(loaded->layout.rotating_joints, m.layout.rotating_joints);
  EXPECT_EQ(loaded->layout.mirror_partner, m.layout.mirror_partner);
  EXPECT_TRUE(loaded->layout.reference[1].isApprox(m.layout.reference[1]));
  EXPECT_EQ(loaded->provenance, m.provenance);
  EXPECT_EQ(loaded->id.size(), 16u);
}

TEST(ModelFileTest, IsReadableAsSafetensorsWithPyTorchLayouts) {
  const std::string path = TempPath("layout.safetensors");
  const Model m = SmallModel();
  ASSERT_TRUE(SaveModel(m, path).ok()) << SaveModel(m, path);
  const std::string bytes = ReadBytes(path);
  std::uint64_t n;
  std::memcpy(&n, bytes.data(), 8);
  EXPECT_EQ(n % 8, 0u);
  const auto header = nlohmann::json::parse(bytes.substr(8, n));
  EXPECT_EQ(header["encoder.conv1.weight"]["shape"], nlohmann::json({8, m.layout.pose_dim(), 5}));
  EXPECT_EQ(header["encoder.conv1.weight"]["dtype"], "F32");
  EXPECT_EQ(header["__metadata__"]["format"], "motionstyle-model");
}

TEST(ModelFileTest, RejectsATruncatedFile) {
  const std::string path = TempPath("truncated.safetensors");
  ASSERT_TRUE(SaveModel(SmallModel(), path).ok());
  const std::string bytes = ReadBytes(path);
  for (std::size_t keep : {std::size_t{0}, std::size_t{5}, std::size_t{100}, bytes.size() - 4}) {
    WriteBytes(path, bytes.substr(0, keep));
    auto loaded = LoadModel(path);
    ASSERT_FALSE(loaded.ok()) << keep;
    EXPECT_THAT(std::string(loaded.status().message()), HasSubstr(path));
  }
  WriteBytes(path, bytes.substr(0, bytes.size() - 4));
  EXPECT_THAT(std::string(LoadModel(path).status().message()), HasSubstr("truncated"));
}

TEST(ModelFileTest, RejectsFlippedWeightBytesByChecksum) {
  const std::string path = TempPath("flipped.safetensors");
  ASSERT_TRUE(SaveModel(SmallModel(), path).ok());
  std::string bytes = ReadBytes(path);
  bytes[bytes.size() - 3] ^= 0x10;
  WriteBytes(path, bytes);
  EXPECT_THAT(std::string(LoadModel(path).status().message()), HasSubstr("checksum mismatch"));
}

TEST(ModelFileTest, RejectsCorruptHeader) {
  const std::string path = TempPath("header.safetensors");
  ASSERT_TRUE(SaveModel(SmallModel(), path).ok());
  std::string bytes = ReadBytes(path);
  bytes[9] = '#';
  WriteBytes(path, bytes);
  EXPECT_THAT(std::string(LoadModel(path).status().message()), HasSubstr("not a JSON object"));
  std::uint64_t huge = 1ull << 40;
  std::memcpy(bytes.data(), &huge, 8);
  WriteBytes(path, bytes);
  EXPECT_THAT(std::string(LoadModel(path).status().message()), HasSubstr("header length"));
}

TEST(ModelFileTest, RejectsMismatchedParts) {
  const std::string path = TempPath("mismatch.safetensors");
  TensorFile file = ModelToTensorFile(SmallModel());
  file.tensors["encoder.conv2.bias"].shape = {3};
  file.tensors["encoder.conv2.bias"].values.resize(3);
  ASSERT_TRUE(WriteTensorFile(file, path).ok());
  EXPECT_THAT(std::string(LoadModel(path).status().message()),
              HasSubstr("tensor 'encoder.conv2.bias': expected shape [4], got [3]"));

  file = ModelToTensorFile(SmallModel());
  file.tensors.erase("normalisation.scale");
  ASSERT_TRUE(WriteTensorFile(file, path).ok());
  EXPECT_THAT(std::string(LoadModel(path).status().message()), HasSubstr("missing tensor 'normalisation.scale'"));

  file = ModelToTensorFile(SmallModel());
  file.metadata["skeleton.parents"] = "[-1, 5]";
  ASSERT_TRUE(WriteTensorFile(file, path).ok());
  EXPECT_THAT(std::string(LoadModel(path).status().message()), HasSubstr("skeleton"));

  file = ModelToTensorFile(SmallModel());
  file.metadata["format"] = "something-else";
  ASSERT_TRUE(WriteTensorFile(file, path).ok());
  EXPECT_THAT(std::string(LoadModel(path).status().message()), HasSubstr("expected metadata format"));

  file = ModelToTensorFile(SmallModel());
  file.tensors["encoder.conv1.bias"].values[0] = std::nan("");
  ASSERT_TRUE(WriteTensorFile(file, path).ok());
  EXPECT_THAT(std::string(LoadModel(path).status().message()), HasSubstr("not finite"));
}

TEST(ModelFileTest, MissingFileSaysSo) {
  auto loaded = LoadModel(TempPath("does-not-exist.safetensors"));
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace motionstyle
