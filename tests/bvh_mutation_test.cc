// Seeded random mutations of a valid BVH text: whatever the damage, ParseBvh must neither
// crash nor hang, and must either succeed with a well-formed Bvh or fail with a
// "<source>:<line>: expected ..., got ..." message. The fuzzer (engine/fuzz/bvh_fuzz.cc)
// explores further; this test runs everywhere, deterministically.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "gtest/gtest.h"
#include "motionstyle/bvh.h"

namespace motionstyle {
namespace {

constexpr char kSource[] = "mutant";

// A valid file: a chain of joints with assorted channel sets, an end site, CRLF on some
// lines, and a few frames of realistic values.
std::string ValidBvh(std::mt19937& random) {
  std::string text =
      "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 90 0\n"
      "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n";
  const char* const kChannels[] = {"CHANNELS 3 Zrotation Xrotation Yrotation",
                                   "CHANNELS 3 Yrotation Xrotation Zrotation",
                                   ("CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
                                    "Yrotation"),
                                   "CHANNELS 1 Xrotation"};
  const int channel_counts[] = {3, 3, 6, 1};
  int channels = 6;
  int depth = 1;
  for (int joint = 0; joint < 6; ++joint, ++depth) {
    const std::string indent(depth, '\t');
    const int kind = joint % 4;
    channels += channel_counts[kind];
    text += indent + "JOINT J" + std::to_string(joint) + (joint % 2 ? "\r\n" : "\n");
    text += indent + "{\n" + indent + "\tOFFSET 1.5 -2.25e-05 3\n";
    text += indent + "\t" + kChannels[kind] + "\n";
  }
  text += std::string(depth, '\t') + "End Site\n" + std::string(depth, '\t') + "{\n" +
          std::string(depth + 1, '\t') + "OFFSET 0 0 0\n" + std::string(depth, '\t') + "}\n";
  while (depth > 0) text += std::string(--depth, '\t') + "}\n";

  constexpr int kFrames = 12;
  text += "MOTION\nFrames: " + std::to_string(kFrames) + "\nFrame Time: 0.0333333\n";
  std::uniform_real_distribution<double> angle(-180, 180);
  char value[32];
  for (int frame = 0; frame < kFrames; ++frame) {
    for (int c = 0; c < channels; ++c) {
      std::snprintf(value, sizeof value, c == 0 ? "%.6f" : " %.4f", angle(random));
      text += value;
    }
    text += "\n";
  }
  return text;
}

// Tokens that hit the parser's decisions: braces, keywords, bad and extreme numbers.
const std::vector<std::string>& InterestingTokens() {
  static const std::vector<std::string> tokens = {"{",
                                                  "}",
                                                  "nan",
                                                  "-inf",
                                                  "1e999",
                                                  "1e-400",
                                                  "CHANNELS 7",
                                                  "CHANNELS 0",
                                                  "CHANNELS -1",
                                                  "JOINT",
                                                  "JOINT X",
                                                  "ROOT R",
                                                  "End Site",
                                                  "End",
                                                  "OFFSET",
                                                  "OFFSET 0 0",
                                                  "MOTION",
                                                  "Frames:",
                                                  "Frames: 99999999999999999999",
                                                  "Frames: 2000000",
                                                  "Frames: -3",
                                                  "Frame Time: 0",
                                                  "Frame Time:",
                                                  "Xrotation",
                                                  "Wrotation",
                                                  "\n",
                                                  "\r\n",
                                                  "\r",
                                                  " ",
                                                  "\t",
                                                  std::string(1, '\0'),
                                                  "+",
                                                  "-",
                                                  ".",
                                                  "e",
                                                  "0x1p3",
                                                  "1,5",
                                                  "\xEF\xBB\xBF",
                                                  "HIERARCHY"};
  return tokens;
}

// Start offsets of the lines of `text`.
std::vector<std::size_t> LineStarts(const std::string& text) {
  std::vector<std::size_t> starts = {0};
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '\n') starts.push_back(i + 1);
  }
  return starts;
}

void Mutate(std::string& text, std::mt19937& random) {
  if (text.empty()) {
    text = "{";
    return;
  }
  const auto pick = [&](std::size_t n) {
    return std::uniform_int_distribution<std::size_t>(0, n - 1)(random);
  };
  const std::size_t at = pick(text.size());
  switch (pick(7)) {
    case 0:  // flip one bit
      text[at] = static_cast<char>(text[at] ^ (1 << pick(8)));
      break;
    case 1:  // overwrite a byte with any value
      text[at] = static_cast<char>(pick(256));
      break;
    case 2:  // delete a short run
      text.erase(at, 1 + pick(20));
      break;
    case 3: {  // insert an interesting token, sometimes with separators
      const std::string& token = InterestingTokens()[pick(InterestingTokens().size())];
      text.insert(at, pick(2) ? token : " " + token + " ");
      break;
    }
    case 4: {  // duplicate a line
      const std::vector<std::size_t> starts = LineStarts(text);
      const std::size_t line = pick(starts.size());
      const std::size_t end = line + 1 < starts.size() ? starts[line + 1] : text.size();
      text.insert(starts[line], text.substr(starts[line], end - starts[line]));
      break;
    }
    case 5: {  // delete a line
      const std::vector<std::size_t> starts = LineStarts(text);
      const std::size_t line = pick(starts.size());
      const std::size_t end = line + 1 < starts.size() ? starts[line + 1] : text.size();
      text.erase(starts[line], end - starts[line]);
      break;
    }
    default:  // truncate
      text.resize(at);
      break;
  }
}

// "mutant:<digits>: expected <...>, got <...>"
bool HasLocatedMessage(std::string_view message) {
  const std::string prefix = std::string(kSource) + ":";
  if (message.substr(0, prefix.size()) != prefix) return false;
  std::size_t i = prefix.size();
  const std::size_t digits_start = i;
  while (i < message.size() && std::isdigit(static_cast<unsigned char>(message[i]))) ++i;
  if (i == digits_start || message.substr(digits_start, 1) == "0") return false;
  return message.substr(i, 11) == ": expected " && message.find(", got ") != std::string::npos;
}

// What ParseBvh promises about a Bvh it returns.
void ExpectWellFormed(const Bvh& bvh, const std::string& text) {
  ASSERT_FALSE(bvh.joints.empty()) << text;
  int channels = 0;
  for (std::size_t i = 0; i < bvh.joints.size(); ++i) {
    ASSERT_LT(bvh.joints[i].parent, static_cast<int>(i)) << text;
    ASSERT_EQ(bvh.joints[i].parent < 0, i == 0) << text;
    channels += static_cast<int>(bvh.joints[i].channels.size());
  }
  ASSERT_EQ(bvh.num_channels(), channels) << text;
  ASSERT_GT(bvh.frame_time, 0) << text;
  ASSERT_TRUE(bvh.motion.allFinite()) << text;
  // And what it returns can be written and read back.
  const absl::StatusOr<Bvh> again = ParseBvh(FormatBvh(bvh), "formatted");
  ASSERT_TRUE(again.ok()) << again.status() << "\n" << text;
  ASSERT_EQ(again->motion, bvh.motion) << text;
}

TEST(BvhMutationTest, NeverCrashesAndAlwaysLocatesTheError) {
  std::mt19937 random(20240611);
  const std::string valid = ValidBvh(random);
  ASSERT_TRUE(ParseBvh(valid, kSource).ok()) << ParseBvh(valid, kSource).status();

  BvhLimits limits;  // small enough that mutations also reach the limits
  limits.max_frames = 100;
  limits.max_joints = 12;
  limits.max_bytes = valid.size() + 2000;

  constexpr int kMutants = 20000;
  int accepted = 0;
  for (int i = 0; i < kMutants; ++i) {
    std::string text = valid;
    const int mutations = 1 + static_cast<int>(random() % 4);
    for (int m = 0; m < mutations; ++m) Mutate(text, random);
    const absl::StatusOr<Bvh> bvh = ParseBvh(text, kSource, limits);
    if (bvh.ok()) {
      ++accepted;
      ExpectWellFormed(*bvh, text);
    } else {
      const absl::StatusCode code = bvh.status().code();
      ASSERT_TRUE(code == absl::StatusCode::kInvalidArgument ||
                  code == absl::StatusCode::kOutOfRange)
          << bvh.status();
      ASSERT_TRUE(HasLocatedMessage(std::string(bvh.status().message()))) << bvh.status() << "\n"
                                                                          << text;
    }
    if (HasFatalFailure()) return;
  }
  // Both outcomes occur, or the mutations are not exercising the parser.
  EXPECT_GT(accepted, 0);
  EXPECT_LT(accepted, kMutants / 2);
}

}  // namespace
}  // namespace motionstyle
