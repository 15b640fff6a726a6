// Unit tests of the BVH layer: what ParseBvh accepts, the exact error for each bad input,
// FormatBvh round trips, and the file functions.
#include "motionstyle/bvh.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <sstream>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace motionstyle {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

// A small skeleton with what exporters vary: a root with its positions after its rotations,
// 3-channel joints in different Euler orders, a 1-channel joint, end sites, tabs, and a value
// in exponent notation. 6 + 3 + 3 + 1 = 13 channels.
constexpr char kMixed[] =
    "HIERARCHY\n"
    "ROOT Hips\n"
    "{\n"
    "\tOFFSET 0 90.5 0\n"
    "\tCHANNELS 6 Zrotation Xrotation Yrotation Xposition Yposition Zposition\n"
    "\tJOINT Spine\n"
    "\t{\n"
    "\t\tOFFSET 0 10.25 1.87007e-05\n"
    "\t\tCHANNELS 3 Yrotation Xrotation Zrotation\n"
    "\t\tJOINT Head\n"
    "\t\t{\n"
    "\t\t\tOFFSET 0 20 0\n"
    "\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n"
    "\t\t\tEnd Site\n"
    "\t\t\t{\n"
    "\t\t\t\tOFFSET 0 8 0\n"
    "\t\t\t}\n"
    "\t\t}\n"
    "\t}\n"
    "\tJOINT LeftKnee\n"
    "\t{\n"
    "\t\tOFFSET 10 -45 0\n"
    "\t\tCHANNELS 1 Xrotation\n"
    "\t\tEnd Site\n"
    "\t\t{\n"
    "\t\t\tOFFSET 0 -40 0\n"
    "\t\t}\n"
    "\t}\n"
    "}\n"
    "MOTION\n"
    "Frames:\t3\n"
    "Frame Time:\t0.0333333\n"
    "1 2 3 4 5 6 7 8 9 10 11 12 13\n"
    "-12.3456 0.000000 -0.000000 1.5e+02 -2.5E-3 7 8 9 10 11 12 13 -90.7126\n"
    "0 0 0 0 0 0 0 0 0 0 0 0 1.87007e-05\n";

// The smallest useful file; the comments give the line numbers the error tests rely on.
constexpr char kMinimal[] =
    "HIERARCHY\n"                                   // 1
    "ROOT Hips\n"                                   // 2
    "{\n"                                           // 3
    "\tOFFSET 0 0 0\n"                              // 4
    "\tCHANNELS 3 Xposition Yposition Zposition\n"  // 5
    "\tEnd Site\n"                                  // 6
    "\t{\n"                                         // 7
    "\t\tOFFSET 0 1 0\n"                            // 8
    "\t}\n"                                         // 9
    "}\n"                                           // 10
    "MOTION\n"                                      // 11
    "Frames: 2\n"                                   // 12
    "Frame Time: 0.1\n"                             // 13
    "1 2 3\n"                                       // 14
    "4 5 6\n";                                      // 15

// `text` with its one occurrence of `from` replaced by `to`.
std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "'" << from << "' is not in the text";
  EXPECT_EQ(text.find(from, at + 1), std::string::npos) << "'" << from << "' is ambiguous";
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

std::string ReplaceAll(std::string text, const std::string& from, const std::string& to) {
  for (std::size_t at = text.find(from); at != std::string::npos;
       at = text.find(from, at + to.size())) {
    text.replace(at, from.size(), to);
  }
  return text;
}

std::string Message(const absl::Status& status) { return std::string(status.message()); }

Bvh ParseOrDie(const std::string& text) {
  absl::StatusOr<Bvh> bvh = ParseBvh(text);
  EXPECT_TRUE(bvh.ok()) << bvh.status();
  return bvh.ok() ? *std::move(bvh) : Bvh{};
}

void ExpectSameBvh(const Bvh& a, const Bvh& b, double tolerance) {
  ASSERT_EQ(a.joints.size(), b.joints.size());
  for (std::size_t i = 0; i < a.joints.size(); ++i) {
    SCOPED_TRACE("joint " + a.joints[i].name);
    EXPECT_EQ(a.joints[i].name, b.joints[i].name);
    EXPECT_EQ(a.joints[i].parent, b.joints[i].parent);
    EXPECT_EQ(a.joints[i].channels, b.joints[i].channels);
    EXPECT_EQ(a.joints[i].has_end_site, b.joints[i].has_end_site);
    EXPECT_LE((a.joints[i].offset - b.joints[i].offset).norm(),
              tolerance * std::max(1.0, a.joints[i].offset.norm()));
    EXPECT_LE((a.joints[i].end_site_offset - b.joints[i].end_site_offset).norm(),
              tolerance * std::max(1.0, a.joints[i].end_site_offset.norm()));
  }
  EXPECT_NEAR(a.frame_time, b.frame_time, tolerance * a.frame_time);
  ASSERT_EQ(a.num_frames(), b.num_frames());
  ASSERT_EQ(a.num_channels(), b.num_channels());
  for (int f = 0; f < a.num_frames(); ++f) {
    for (int c = 0; c < a.num_channels(); ++c) {
      const double x = a.motion(f, c);
      ASSERT_NEAR(x, b.motion(f, c), tolerance * std::max(1.0, std::abs(x)))
          << "frame " << f << ", channel " << c;
    }
  }
}

// Parses `text` and expects failure with `code` and every one of `parts` in the message.
void ExpectError(const std::string& text, absl::StatusCode code,
                 std::initializer_list<std::string> parts, const BvhLimits& limits = {}) {
  const absl::StatusOr<Bvh> bvh = ParseBvh(text, "<memory>", limits);
  ASSERT_FALSE(bvh.ok()) << "parsed:\n" << text;
  EXPECT_EQ(bvh.status().code(), code) << bvh.status();
  for (const std::string& part : parts) EXPECT_THAT(Message(bvh.status()), HasSubstr(part));
}

void ExpectInvalid(const std::string& text, std::initializer_list<std::string> parts) {
  ExpectError(text, absl::StatusCode::kInvalidArgument, parts);
}

// ---- What is accepted ----------------------------------------------------------------------

TEST(ChannelNameTest, NamesEveryChannelAsFilesDo) {
  EXPECT_EQ(ChannelName(Channel::kXposition), "Xposition");
  EXPECT_EQ(ChannelName(Channel::kYposition), "Yposition");
  EXPECT_EQ(ChannelName(Channel::kZposition), "Zposition");
  EXPECT_EQ(ChannelName(Channel::kXrotation), "Xrotation");
  EXPECT_EQ(ChannelName(Channel::kYrotation), "Yrotation");
  EXPECT_EQ(ChannelName(Channel::kZrotation), "Zrotation");
}

TEST(ParseBvhTest, ReadsHierarchyWithMixedChannelOrders) {
  const Bvh bvh = ParseOrDie(kMixed);
  ASSERT_EQ(bvh.joints.size(), 4u);
  const BvhJoint& hips = bvh.joints[0];
  EXPECT_EQ(hips.name, "Hips");
  EXPECT_EQ(hips.parent, -1);
  EXPECT_EQ(hips.offset, Eigen::Vector3d(0, 90.5, 0));
  EXPECT_EQ(hips.channels,
            (std::vector<Channel>{Channel::kZrotation, Channel::kXrotation, Channel::kYrotation,
                                  Channel::kXposition, Channel::kYposition, Channel::kZposition}));
  EXPECT_FALSE(hips.has_end_site);

  const BvhJoint& spine = bvh.joints[1];
  EXPECT_EQ(spine.name, "Spine");
  EXPECT_EQ(spine.parent, 0);
  EXPECT_DOUBLE_EQ(spine.offset.z(), 1.87007e-05);
  EXPECT_EQ(spine.channels,
            (std::vector<Channel>{Channel::kYrotation, Channel::kXrotation, Channel::kZrotation}));

  const BvhJoint& head = bvh.joints[2];
  EXPECT_EQ(head.parent, 1);
  EXPECT_TRUE(head.has_end_site);
  EXPECT_EQ(head.end_site_offset, Eigen::Vector3d(0, 8, 0));

  const BvhJoint& knee = bvh.joints[3];
  EXPECT_EQ(knee.name, "LeftKnee");
  EXPECT_EQ(knee.parent, 0);
  EXPECT_EQ(knee.channels, std::vector<Channel>{Channel::kXrotation});
  EXPECT_TRUE(knee.has_end_site);
  EXPECT_EQ(knee.end_site_offset, Eigen::Vector3d(0, -40, 0));
}

TEST(ParseBvhTest, ReadsMotionInFileOrder) {
  const Bvh bvh = ParseOrDie(kMixed);
  EXPECT_DOUBLE_EQ(bvh.frame_time, 0.0333333);
  ASSERT_EQ(bvh.num_frames(), 3);
  ASSERT_EQ(bvh.num_channels(), 13);
  for (int c = 0; c < 13; ++c) EXPECT_EQ(bvh.motion(0, c), c + 1);
  EXPECT_EQ(bvh.motion(1, 0), -12.3456);
  EXPECT_EQ(bvh.motion(1, 1), 0.0);
  EXPECT_TRUE(std::signbit(bvh.motion(1, 2)));  // "-0.000000" keeps its sign
  EXPECT_EQ(bvh.motion(1, 3), 150.0);
  EXPECT_EQ(bvh.motion(1, 4), -0.0025);
  EXPECT_EQ(bvh.motion(1, 12), -90.7126);
  EXPECT_EQ(bvh.motion(2, 12), 1.87007e-05);
}

TEST(ParseBvhTest, FirstChannelIsTheColumnOfAJointsChannels) {
  const Bvh bvh = ParseOrDie(kMixed);
  EXPECT_EQ(bvh.first_channel(0), 0);
  EXPECT_EQ(bvh.first_channel(1), 6);
  EXPECT_EQ(bvh.first_channel(2), 9);
  EXPECT_EQ(bvh.first_channel(3), 12);
}

TEST(ParseBvhTest, CrlfReadsLikeLf) {
  ExpectSameBvh(ParseOrDie(ReplaceAll(kMixed, "\n", "\r\n")), ParseOrDie(kMixed), 0);
}

TEST(ParseBvhTest, AnyWhitespaceReadsLikeTabs) {
  std::string spaced = ReplaceAll(kMixed, "\t", "    ");
  spaced = ReplaceAll(spaced, " 2 3 4 ", " \t 2\t3  4   ");  // mixed separators
  spaced = ReplaceAll(spaced, "{\n", "{   \n\n");            // trailing blanks, blank lines
  spaced = ReplaceAll(spaced, "CHANNELS 3", "CHANNELS\t 3");
  spaced = Replace(spaced, "0 0 1.87007e-05\n", "0 0 1.87007e-05 \t \n\n\n  \n");  // after the end
  ExpectSameBvh(ParseOrDie(spaced), ParseOrDie(kMixed), 0);
}

TEST(ParseBvhTest, AcceptsLastLineWithoutNewlineAndByteOrderMark) {
  std::string text = "\xEF\xBB\xBF" + std::string(kMixed);
  text.pop_back();
  ExpectSameBvh(ParseOrDie(text), ParseOrDie(kMixed), 0);
}

TEST(ParseBvhTest, AcceptsBraceOnTheNameLine) {
  const std::string text = Replace(kMinimal, "ROOT Hips\n{\n", "ROOT Hips {\n");
  EXPECT_EQ(ParseOrDie(text).joints[0].name, "Hips");
}

TEST(ParseBvhTest, KeepsNamesWithSpaces) {
  const Bvh bvh = ParseOrDie(Replace(kMinimal, "ROOT Hips", "ROOT Bip01 L Thigh  "));
  EXPECT_EQ(bvh.joints[0].name, "Bip01 L Thigh");
  EXPECT_EQ(ParseOrDie(FormatBvh(bvh)).joints[0].name, "Bip01 L Thigh");
}

TEST(ParseBvhTest, AcceptsLeadingPlusAndExponents) {
  const Bvh bvh = ParseOrDie(Replace(kMinimal, "1 2 3\n", "+1.5 1E2 -3e-3\n"));
  EXPECT_EQ(bvh.motion(0, 0), 1.5);
  EXPECT_EQ(bvh.motion(0, 1), 100.0);
  EXPECT_EQ(bvh.motion(0, 2), -0.003);
}

TEST(ParseBvhTest, AcceptsZeroFrames) {
  const std::string text =
      Replace(Replace(kMinimal, "Frames: 2", "Frames: 0"), "1 2 3\n4 5 6\n", "");
  const Bvh bvh = ParseOrDie(text);
  EXPECT_EQ(bvh.num_frames(), 0);
  EXPECT_EQ(bvh.num_channels(), 3);
}

TEST(ParseBvhTest, AcceptsDeepHierarchies) {
  // 1000 nested joints: the parser must not recurse per level.
  constexpr int kDepth = 1000;
  std::string text = "HIERARCHY\n";
  for (int i = 0; i < kDepth; ++i) {
    text += (i == 0 ? "ROOT j" : "JOINT j") + std::to_string(i) +
            "\n{\nOFFSET 0 1 0\nCHANNELS 1 Zrotation\n";
  }
  for (int i = 0; i < kDepth; ++i) text += "}\n";
  text += "MOTION\nFrames: 1\nFrame Time: 0.01\n";
  for (int i = 0; i < kDepth; ++i) text += "0.5 ";
  text += "\n";
  BvhLimits limits;
  limits.max_joints = kDepth;
  const absl::StatusOr<Bvh> bvh = ParseBvh(text, "deep", limits);
  ASSERT_TRUE(bvh.ok()) << bvh.status();
  EXPECT_EQ(bvh->joints.back().parent, kDepth - 2);
  EXPECT_EQ(bvh->num_channels(), kDepth);
  EXPECT_EQ(ParseOrDie(FormatBvh(*bvh)).joints.back().parent, kDepth - 2);
}

// ---- Writing ---------------------------------------------------------------------------------

TEST(FormatBvhTest, RoundTripsWithinOneMillionth) {
  const Bvh bvh = ParseOrDie(kMixed);
  const std::string text = FormatBvh(bvh);
  ExpectSameBvh(ParseOrDie(text), bvh, 1e-6);
  EXPECT_EQ(FormatBvh(ParseOrDie(text)), text);  // and the text itself is stable
}

TEST(FormatBvhTest, RoundTripsAwkwardValuesExactly) {
  Bvh bvh = ParseOrDie(kMinimal);
  bvh.motion << 1.0 / 3, -2.2250738585072014e-308, 1.7976931348623157e308,  //
      -0.0, 123456789.123456789, 4.9406564584124654e-324;
  bvh.frame_time = 1.0 / 120;
  const Bvh back = ParseOrDie(FormatBvh(bvh));
  EXPECT_EQ(back.motion, bvh.motion);
  EXPECT_EQ(back.frame_time, bvh.frame_time);
}

TEST(FormatBvhTest, WritesTabsLfAndTheStandardKeywords) {
  const std::string text = FormatBvh(ParseOrDie(ReplaceAll(kMixed, "\n", "\r\n")));
  EXPECT_THAT(text, Not(HasSubstr("\r")));
  EXPECT_THAT(text, HasSubstr("HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 90.5 0\n"
                              "\tCHANNELS 6 Zrotation Xrotation Yrotation Xposition Yposition "
                              "Zposition\n\tJOINT Spine\n\t{\n"));
  EXPECT_THAT(text, HasSubstr("\t\t\tEnd Site\n\t\t\t{\n\t\t\t\tOFFSET 0 8 0\n\t\t\t}\n\t\t}\n\t}\n"
                              "\tJOINT LeftKnee\n"));
  EXPECT_THAT(text, HasSubstr("\n}\nMOTION\nFrames:\t3\nFrame Time:\t0.0333333\n"
                              "1 2 3 4 5 6 7 8 9 10 11 12 13\n"));
}

// ---- Errors: each names the line and what was expected ---------------------------------------

TEST(ParseBvhErrorTest, EmptyInput) {
  ExpectInvalid("", {"<memory>:1: expected BVH text starting with 'HIERARCHY', got empty input"});
  ExpectInvalid(" \r\n\t\n", {"<memory>:1: expected", "got empty input"});
}

TEST(ParseBvhErrorTest, MissingHierarchyKeyword) {
  ExpectInvalid(Replace(kMinimal, "HIERARCHY\n", "\n"),
                {"<memory>:2: expected 'HIERARCHY', got 'ROOT'"});
}

TEST(ParseBvhErrorTest, MissingClosingBraceAtEndOfInput) {
  ExpectInvalid(std::string(kMinimal).substr(0, std::string(kMinimal).find("}\nMOTION")),
                {"<memory>:9: expected '}' closing joint 'Hips' (opened at line 2), got end of "
                 "input"});
}

TEST(ParseBvhErrorTest, MissingClosingBraceBeforeMotion) {
  ExpectInvalid(Replace(kMinimal, "\t}\n}\n", "\t}\n"),
                {"<memory>:10: expected 'JOINT', 'End Site' or '}', got 'MOTION'"});
}

TEST(ParseBvhErrorTest, ExtraClosingBrace) {
  ExpectInvalid(Replace(kMinimal, "}\nMOTION", "}\n}\nMOTION"),
                {"<memory>:11: expected 'MOTION' after the root joint's closing '}', got an "
                 "extra '}'"});
}

TEST(ParseBvhErrorTest, SecondRoot) {
  const std::string root = "ROOT Other\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n}\n";
  ExpectInvalid(Replace(kMinimal, "MOTION", root + "MOTION"),
                {"<memory>:11: expected 'MOTION' after the root joint (one skeleton per file), "
                 "got a second 'ROOT'"});
}

TEST(ParseBvhErrorTest, UnknownChannelName) {
  ExpectInvalid(Replace(kMinimal, "Yposition", "Wrotation"),
                {"<memory>:5: expected a channel name (Xposition, Yposition, Zposition, "
                 "Xrotation, Yrotation or Zrotation), got 'Wrotation'"});
}

TEST(ParseBvhErrorTest, ChannelCountDisagreesWithNames) {
  ExpectInvalid(Replace(kMinimal, "CHANNELS 3", "CHANNELS 4"),
                {"<memory>:5: expected 4 channel names after 'CHANNELS 4', got 3"});
  ExpectInvalid(Replace(kMinimal, "CHANNELS 3", "CHANNELS 2"),
                {"<memory>:5: expected 2 channel names after 'CHANNELS 2', got 3"});
}

TEST(ParseBvhErrorTest, ChannelCountOutOfRange) {
  ExpectInvalid(Replace(kMinimal, "CHANNELS 3", "CHANNELS 7"),
                {"<memory>:5: expected a channel count from 0 to 6 after 'CHANNELS', got '7'"});
  ExpectInvalid(Replace(kMinimal, "CHANNELS 3", "CHANNELS three"),
                {"<memory>:5: expected a channel count", "got 'three'"});
}

TEST(ParseBvhErrorTest, RepeatedChannel) {
  ExpectInvalid(Replace(kMinimal, "Yposition", "Xposition"),
                {"<memory>:5: expected each channel at most once per joint, got 'Xposition' "
                 "twice"});
}

TEST(ParseBvhErrorTest, NoChannelsAtAll) {
  ExpectInvalid(Replace(kMinimal, "CHANNELS 3 Xposition Yposition Zposition", "CHANNELS 0"),
                {"<memory>:11: expected at least one channel in the hierarchy, got none"});
}

TEST(ParseBvhErrorTest, OffsetWithWrongCount) {
  ExpectInvalid(Replace(kMinimal, "\tOFFSET 0 0 0\n", "\tOFFSET 0 0\n"),
                {"<memory>:4: expected 3 numbers after 'OFFSET', got 2"});
  ExpectInvalid(Replace(kMinimal, "\tOFFSET 0 0 0\n", "\tOFFSET 0 0 0 0\n"),
                {"<memory>:4: expected 3 numbers after 'OFFSET', got 4"});
}

TEST(ParseBvhErrorTest, OffsetNotFinite) {
  ExpectInvalid(Replace(kMinimal, "OFFSET 0 1 0", "OFFSET 0 nan 0"),
                {"<memory>:8: expected a finite number in OFFSET, got 'nan'"});
}

TEST(ParseBvhErrorTest, MissingOffsetOrChannels) {
  ExpectInvalid(Replace(kMinimal, "\tOFFSET 0 0 0\n", ""),
                {"<memory>:4: expected 'OFFSET', got 'CHANNELS'"});
  ExpectInvalid(Replace(kMinimal, "\tCHANNELS 3 Xposition Yposition Zposition\n", ""),
                {"<memory>:5: expected 'CHANNELS', got 'End'"});
}

TEST(ParseBvhErrorTest, SecondEndSite) {
  const std::string end_site = "\tEnd Site\n\t{\n\t\tOFFSET 0 1 0\n\t}\n";
  ExpectInvalid(Replace(kMinimal, end_site, end_site + end_site),
                {"<memory>:10: expected one End Site per joint (joint 'Hips' has one already), "
                 "got a second 'End Site'"});
}

TEST(ParseBvhErrorTest, EndSiteWithoutClosingBrace) {
  ExpectInvalid(Replace(kMinimal, "\t}\n}\n", "\tJOINT Toe\n"),
                {"<memory>:9: expected '}' closing the End Site of line 6, got 'JOINT'"});
}

TEST(ParseBvhErrorTest, MissingJointName) {
  ExpectInvalid(Replace(kMinimal, "ROOT Hips", "ROOT"),
                {"<memory>:2: expected a joint name after 'ROOT', got end of line"});
}

TEST(ParseBvhErrorTest, DuplicateJointName) {
  const std::string child = "\tJOINT Hips\n\t{\n\t\tOFFSET 0 0 0\n\t\tCHANNELS 0\n\t}\n";
  ExpectInvalid(Replace(kMinimal, "\tEnd Site", child + "\tEnd Site"),
                {"<memory>:6: expected a unique joint name, got 'Hips' again (first defined at "
                 "line 2)"});
}

TEST(ParseBvhErrorTest, MissingMotionSection) {
  ExpectInvalid(std::string(kMinimal).substr(0, std::string(kMinimal).find("MOTION")),
                {"<memory>:10: expected 'MOTION' after the hierarchy, got end of input"});
  ExpectInvalid(Replace(kMinimal, "MOTION", "MOTIONS"),
                {"<memory>:11: expected 'MOTION' after the hierarchy, got 'MOTIONS'"});
}

TEST(ParseBvhErrorTest, MissingFramesLine) {
  ExpectInvalid(Replace(kMinimal, "Frames: 2\n", ""),
                {"<memory>:12: expected 'Frames:', got 'Frame'"});
}

TEST(ParseBvhErrorTest, NegativeFrameCount) {
  ExpectInvalid(Replace(kMinimal, "Frames: 2", "Frames: -2"),
                {"<memory>:12: expected a non-negative frame count after 'Frames:', got '-2'"});
}

TEST(ParseBvhErrorTest, NonIntegerFrameCount) {
  ExpectInvalid(Replace(kMinimal, "Frames: 2", "Frames: 2.5"),
                {"<memory>:12: expected an integer frame count after 'Frames:', got '2.5'"});
  ExpectInvalid(Replace(kMinimal, "Frames: 2", "Frames:"),
                {"<memory>:12: expected a frame count after 'Frames:', got end of line"});
  ExpectInvalid(Replace(kMinimal, "Frames: 2", "Frames: 2 3"),
                {"<memory>:12: expected end of line after the frame count, got '3'"});
}

TEST(ParseBvhErrorTest, MissingFrameTime) {
  ExpectInvalid(Replace(kMinimal, "Frame Time: 0.1\n", ""),
                {"<memory>:13: expected 'Frame Time:', got '1'"});
  ExpectInvalid(Replace(kMinimal, "Frame Time: 0.1", "Frame Time:"),
                {"<memory>:13: expected a frame time after 'Frame Time:', got end of line"});
  ExpectInvalid(Replace(kMinimal, "Frame Time: 0.1", "Frame Time: fast"),
                {"<memory>:13: expected a number after 'Frame Time:', got 'fast'"});
}

TEST(ParseBvhErrorTest, FrameTimeNotPositive) {
  ExpectInvalid(Replace(kMinimal, "Frame Time: 0.1", "Frame Time: 0"),
                {"<memory>:13: expected a Frame Time > 0, got '0'"});
  ExpectInvalid(Replace(kMinimal, "Frame Time: 0.1", "Frame Time: -0.033"),
                {"<memory>:13: expected a Frame Time > 0, got '-0.033'"});
  ExpectInvalid(Replace(kMinimal, "Frame Time: 0.1", "Frame Time: inf"),
                {"<memory>:13: expected a finite number after 'Frame Time:', got 'inf'"});
}

TEST(ParseBvhErrorTest, MotionLineWithTooFewValues) {
  ExpectInvalid(Replace(kMinimal, "4 5 6\n", "4 5\n"),
                {"<memory>:15: expected 3 values in frame 2, got 2"});
}

TEST(ParseBvhErrorTest, MotionLineWithTooManyValues) {
  ExpectInvalid(Replace(kMinimal, "1 2 3\n", "1 2 3 4 5\n"),
                {"<memory>:14: expected 3 values in frame 1, got 5"});
}

TEST(ParseBvhErrorTest, FrameSpreadOverTwoLines) {
  ExpectInvalid(Replace(kMinimal, "1 2 3\n", "1 2\n3\n"),
                {"<memory>:14: expected 3 values in frame 1, got 2"});
}

TEST(ParseBvhErrorTest, BlankLineBetweenFrames) {
  ExpectInvalid(Replace(kMinimal, "1 2 3\n", "1 2 3\n\n"),
                {"<memory>:15: expected 3 values in frame 2, got 0"});
}

TEST(ParseBvhErrorTest, NonNumericValue) {
  ExpectInvalid(Replace(kMinimal, "4 5 6", "4 five 6"),
                {"<memory>:15: expected a number (frame 2, value 2), got 'five'"});
  ExpectInvalid(Replace(kMinimal, "4 5 6", "4 5,5 6"),
                {"<memory>:15: expected a number (frame 2, value 2), got '5,5'"});
  ExpectInvalid(Replace(kMinimal, "4 5 6", "4 5 6e"),
                {"<memory>:15: expected a number (frame 2, value 3), got '6e'"});
}

TEST(ParseBvhErrorTest, NanAndInfiniteValues) {
  ExpectInvalid(Replace(kMinimal, "1 2 3", "1 nan 3"),
                {"<memory>:14: expected a finite number (frame 1, value 2), got 'nan'"});
  ExpectInvalid(Replace(kMinimal, "1 2 3", "1 2 -inf"),
                {"<memory>:14: expected a finite number (frame 1, value 3), got '-inf'"});
  ExpectInvalid(Replace(kMinimal, "1 2 3", "1 2 Infinity"),
                {"<memory>:14: expected a finite number (frame 1, value 3), got 'Infinity'"});
}

TEST(ParseBvhErrorTest, ValueOutOfDoubleRange) {
  ExpectInvalid(Replace(kMinimal, "4 5 6", "1e999 5 6"),
                {"<memory>:15: expected a number within double range (frame 2, value 1), got "
                 "'1e999'"});
}

TEST(ParseBvhErrorTest, TruncatedFile) {
  ExpectInvalid(Replace(kMinimal, "Frames: 2", "Frames: 5"),
                {"<memory>:15: expected 5 frames as 'Frames:' on line 12 says, got 2"});
  // Blank lines after the data do not hide the truncation.
  ExpectInvalid(Replace(kMinimal, "Frames: 2", "Frames: 3") + "\n \n",
                {"expected 3 frames as 'Frames:' on line 12 says, got 2"});
}

TEST(ParseBvhTest, MoreWholeMotionLinesThanFramesReadsTheAnnouncedOnesWithAWarning) {
  // A real exporter's off-by-one (assimp's Boxing_Toes.bvh: Frames: 3069, 3070 lines).
  const absl::StatusOr<Bvh> bvh = ParseBvh(Replace(kMinimal, "Frames: 2", "Frames: 1"));
  ASSERT_TRUE(bvh.ok()) << bvh.status();
  EXPECT_EQ(bvh->num_frames(), 1);
  EXPECT_EQ(bvh->motion(0, 0), 1);
  ASSERT_EQ(bvh->warnings.size(), 1u);
  EXPECT_EQ(bvh->warnings[0],
            "<memory>:15: 'Frames:' on line 12 announces 1 frames but 1 more motion line follows; read the 1 "
            "announced frames and ignored the rest");
  const absl::StatusOr<Bvh> exact = ParseBvh(kMinimal);
  ASSERT_TRUE(exact.ok());
  EXPECT_TRUE(exact->warnings.empty());
}

TEST(ParseBvhErrorTest, MoreMotionDataThanFramesThatIsNoWholeFrame) {
  ExpectInvalid(Replace(kMinimal, "Frames: 2", "Frames: 1") + "7\n",
                {"<memory>:15: expected end of input after the 1 frames that 'Frames:' on line "
                 "12 announces, got more motion data '4'"});
  ExpectInvalid(Replace(Replace(kMinimal, "Frames: 2", "Frames: 1"), "4 5 6", "4 5 x"),
                {"announces, got more motion data '4'"});
}

TEST(ParseBvhErrorTest, LyingFrameCountAllocatesNothingLarge) {
  // 2 million frames of 3 channels would be 48 MB; the text holds 2 frames.
  ExpectInvalid(Replace(kMinimal, "Frames: 2", "Frames: 2000000"),
                {"expected 2000000 frames", "got 2"});
}

TEST(ParseBvhErrorTest, LongTokensAreCutShortAndEscaped) {
  const std::string garbage(10000, 'x');
  const absl::StatusOr<Bvh> bvh = ParseBvh(Replace(kMinimal, "4 5 6", "4 5 " + garbage));
  ASSERT_FALSE(bvh.ok());
  EXPECT_LT(bvh.status().message().size(), 200u);
  EXPECT_THAT(Message(bvh.status()), HasSubstr("got 'xxxxxxxxxx"));
  EXPECT_THAT(Message(bvh.status()), HasSubstr("...'"));
  ExpectInvalid(Replace(kMinimal, "4 5 6", "4 5 \x01\x7f"),
                {"<memory>:15: expected a number (frame 2, value 3), got '\\x01\\x7f'"});
}

// ---- Limits ----------------------------------------------------------------------------------

TEST(ParseBvhLimitTest, TooManyBytes) {
  BvhLimits limits;
  limits.max_bytes = 100;
  ExpectError(kMinimal, absl::StatusCode::kOutOfRange,
              {"<memory>:1: expected at most 100 bytes of text (BvhLimits::max_bytes), got ",
               std::to_string(std::string(kMinimal).size()) + " bytes"},
              limits);
}

TEST(ParseBvhLimitTest, TooManyFrames) {
  BvhLimits limits;
  limits.max_frames = 1;
  ExpectError(kMinimal, absl::StatusCode::kOutOfRange,
              {"<memory>:12: expected at most 1 frames (BvhLimits::max_frames), got '2'"}, limits);
  ExpectError(Replace(kMinimal, "Frames: 2", "Frames: 99999999999999999999999"),
              absl::StatusCode::kOutOfRange,
              {"<memory>:12: expected at most 2000000 frames (BvhLimits::max_frames), got "
               "'99999999999999999999999'"});
}

TEST(ParseBvhLimitTest, TooManyJoints) {
  BvhLimits limits;
  limits.max_joints = 1;  // the root fits, its end site does not
  ExpectError(kMinimal, absl::StatusCode::kOutOfRange,
              {"<memory>:6: expected at most 1 joints and end sites (BvhLimits::max_joints), got "
               "more"},
              limits);
  limits.max_joints = 2;
  EXPECT_TRUE(ParseBvh(kMinimal, "<memory>", limits).ok());
}

TEST(ParseBvhLimitTest, SourceNameIsUsedInMessages) {
  const absl::StatusOr<Bvh> bvh = ParseBvh(Replace(kMinimal, "4 5 6", "4 5"), "walk.bvh");
  ASSERT_FALSE(bvh.ok());
  EXPECT_THAT(Message(bvh.status()), HasSubstr("walk.bvh:15: expected 3 values in frame 2"));
}

// ---- Files -----------------------------------------------------------------------------------

class BvhFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::path(::testing::TempDir()) /
           ("bvh_test-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::string PathOf(const std::string& name) const { return (dir_ / name).string(); }

  std::filesystem::path dir_;
};

TEST_F(BvhFileTest, WritesAndReadsBack) {
  const Bvh bvh = ParseOrDie(kMixed);
  const std::string path = PathOf("mixed.bvh");
  ASSERT_TRUE(WriteBvhFile(bvh, path).ok());
  const absl::StatusOr<Bvh> back = ReadBvhFile(path);
  ASSERT_TRUE(back.ok()) << back.status();
  ExpectSameBvh(*back, bvh, 1e-6);
  // The temporary file was renamed, not left behind.
  int files = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(dir_)) ++files;
  EXPECT_EQ(files, 1);
}

TEST_F(BvhFileTest, WriteReplacesAnExistingFile) {
  const std::string path = PathOf("walk.bvh");
  std::ofstream(path) << "old";
  ASSERT_TRUE(WriteBvhFile(ParseOrDie(kMinimal), path).ok());
  const absl::StatusOr<Bvh> back = ReadBvhFile(path);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->num_frames(), 2);
}

TEST_F(BvhFileTest, ReadingAMissingFileNamesIt) {
  const std::string path = PathOf("missing.bvh");
  const absl::StatusOr<Bvh> bvh = ReadBvhFile(path);
  ASSERT_FALSE(bvh.ok());
  EXPECT_EQ(bvh.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(Message(bvh.status()), HasSubstr(path + ": cannot open"));
  EXPECT_THAT(Message(bvh.status()), HasSubstr("No such file or directory"));
}

TEST_F(BvhFileTest, ReadingADirectoryFails) {
  const absl::StatusOr<Bvh> bvh = ReadBvhFile(dir_.string());
  ASSERT_FALSE(bvh.ok());
  EXPECT_THAT(Message(bvh.status()), HasSubstr(dir_.string()));
}

TEST_F(BvhFileTest, ParseErrorsNameThePath) {
  const std::string path = PathOf("short.bvh");
  std::ofstream(path) << Replace(kMinimal, "4 5 6", "4 5");
  const absl::StatusOr<Bvh> bvh = ReadBvhFile(path);
  ASSERT_FALSE(bvh.ok());
  EXPECT_EQ(bvh.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(Message(bvh.status()), HasSubstr(path + ":15: expected 3 values in frame 2, got 2"));
}

TEST_F(BvhFileTest, FileOverMaxBytesIsRefusedBeforeReading) {
  const std::string path = PathOf("big.bvh");
  std::ofstream(path) << kMinimal;
  BvhLimits limits;
  limits.max_bytes = 10;
  const absl::StatusOr<Bvh> bvh = ReadBvhFile(path, limits);
  ASSERT_FALSE(bvh.ok());
  EXPECT_EQ(bvh.status().code(), absl::StatusCode::kOutOfRange);
  EXPECT_THAT(Message(bvh.status()),
              HasSubstr(path + ":1: expected at most 10 bytes (BvhLimits::max_bytes), got " +
                        std::to_string(std::string(kMinimal).size()) + " bytes"));
}

TEST_F(BvhFileTest, WritingIntoAMissingDirectoryNamesThePath) {
  const std::string path = PathOf("no/such/dir/out.bvh");
  const absl::Status status = WriteBvhFile(ParseOrDie(kMinimal), path);
  ASSERT_FALSE(status.ok());
  EXPECT_EQ(status.code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(Message(status), HasSubstr(path + ": cannot create"));
}

}  // namespace
}  // namespace motionstyle
