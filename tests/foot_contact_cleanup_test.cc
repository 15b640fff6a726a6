// The foot-contact clean-up on synthetic walks whose planted feet are made to slide: it
// removes most of the sliding at full strength, nothing with zero weights, keeps every bone
// length and leaves the frames away from contacts alone.
#include "motionstyle/foot_contact_cleanup.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "motionstyle/gait.h"
#include "motionstyle/metrics.h"
#include "motionstyle/synthetic_motion.h"
#include "test_data.h"

namespace motionstyle {
namespace {

FeatureLayout SyntheticLayout() {
  absl::StatusOr<FeatureLayout> layout = MakeFeatureLayout(SyntheticSkeleton(), 30);
  EXPECT_TRUE(layout.ok()) << layout.status();
  return *layout;
}

Clip Walk(int frames = 240) {
  SyntheticWalk walk;
  walk.frames = frames;
  walk.cadence = 1.6;
  return MakeSyntheticWalk(walk);
}

// The walk with its root drifting sideways and back and forth (a 0.7 Hz sinusoid of `amplitude`
// cm on X and half of it on Z), so the feet slide while they are down. (The synthetic walk
// already slides: its legs swing at a fixed amplitude whatever the root's speed, so a "planted"
// foot moves ~200 cm/s by FootSkating; the drift adds sideways sliding on top.)
Clip SlidingWalk(double amplitude = 6) {
  Clip clip = Walk();
  for (int f = 0; f < clip.num_frames; ++f) {
    const double t = f / clip.frame_rate;
    clip.translation(f, 0) += Vec3(amplitude * std::sin(2 * M_PI * 0.7 * t), 0, 0.5 * amplitude * std::sin(2 * M_PI * 0.7 * t + 1));
  }
  return clip;
}

double RotationDifference(const Quat& a, const Quat& b) { return a.angularDistance(b); }

TEST(FootContactCleanup, RemovesMostOfTheSlidingAtFullStrength) {
  const FeatureLayout layout = SyntheticLayout();
  const Clip walk = Walk(), sliding = SlidingWalk();
  // The synthetic walk's feet glide (about 200 cm/s: its legs swing whatever the root
  // speed), far past the default glide limit, so the limit is lifted to exercise the IK.
  FootCleanupOptions full;
  full.strength = 1;
  full.max_correction = 1e9;
  FootCleanupOptions default_pull;
  default_pull.max_correction = 1e9;
  const Clip cleaned = CleanUpFootContacts(layout, sliding, full);
  const Clip half = CleanUpFootContacts(layout, sliding, default_pull);
  const double before = FootSkating(layout, sliding), after = FootSkating(layout, cleaned);
  std::printf("foot skating (cm/s): walk %.1f, with the drift %.1f, cleaned at strength 1 %.1f, at the default %.1f %.1f\n",
              FootSkating(layout, walk), before, after, default_pull.strength, FootSkating(layout, half));
  ASSERT_GT(before, 5);
  EXPECT_LE(after, 0.25 * before);
  EXPECT_LT(FootSkating(layout, half), before);
  EXPECT_TRUE(AllFinite(cleaned));
  const double bones = std::max(MaxBoneLengthError(cleaned, sliding), MaxBoneLengthError(half, sliding));
  std::printf("largest bone-length error after the clean-up: %.2g cm\n", bones);
  EXPECT_LE(bones, 1e-4);
}

TEST(FootContactCleanup, CorrectionsAreCapped) {
  const FeatureLayout layout = SyntheticLayout();
  const Clip sliding = SlidingWalk();
  FootCleanupOptions options;
  options.strength = 1;
  options.max_correction = 3;
  const Clip out = CleanUpFootContacts(layout, sliding, options);
  const FootJoints feet = FindFeet(layout);
  const std::vector<Vec3> before = WorldPositions(sliding), after = WorldPositions(out);
  double largest = 0;
  for (int f = 0; f < out.num_frames; ++f)
    for (int foot : {feet.left, feet.right}) {
      Vec3 d = after[f * out.num_joints() + foot] - before[f * out.num_joints() + foot];
      d.y() = 0;
      largest = std::max(largest, d.norm());
    }
  EXPECT_LE(largest, 3 + 0.3);  // the IK lands within a few mm of its target
  EXPECT_GT(largest, 1);
}

TEST(FootContactCleanup, ZeroWeightsLeaveTheClipAlone) {
  const FeatureLayout layout = SyntheticLayout();
  const Clip sliding = SlidingWalk();
  FootCleanupOptions full;
  full.strength = 1;
  const Clip out = CleanUpFootContacts(layout, sliding, full, std::vector<double>(sliding.num_frames, 0.0));
  ASSERT_EQ(out.num_frames, sliding.num_frames);
  for (std::size_t i = 0; i < out.rotations.size(); ++i) {
    ASSERT_EQ(out.rotations[i].coeffs(), sliding.rotations[i].coeffs()) << i;
    ASSERT_EQ(out.translations[i], sliding.translations[i]) << i;
  }
  EXPECT_DOUBLE_EQ(FootSkating(layout, out), FootSkating(layout, sliding));
}

TEST(FootContactCleanup, WeightsScaleThePullPerFrame) {
  const FeatureLayout layout = SyntheticLayout();
  const Clip sliding = SlidingWalk();
  FootCleanupOptions full;
  full.strength = 1;
  full.max_correction = 1e9;
  // Weight 1 in the first half, 0 in the second: only the first half changes.
  std::vector<double> weight(sliding.num_frames, 0.0);
  std::fill(weight.begin(), weight.begin() + sliding.num_frames / 2, 1.0);
  const Clip out = CleanUpFootContacts(layout, sliding, full, weight);
  int changed_first = 0, changed_second = 0;
  for (int f = 0; f < sliding.num_frames; ++f)
    for (int j = 0; j < sliding.num_joints(); ++j)
      if (out.rotation(f, j).coeffs() != sliding.rotation(f, j).coeffs())
        ++(f < sliding.num_frames / 2 ? changed_first : changed_second);
  EXPECT_GT(changed_first, 0);
  EXPECT_EQ(changed_second, 0);
}

TEST(FootContactCleanup, FramesAwayFromContactsAreUntouched) {
  const FeatureLayout layout = SyntheticLayout();
  const Clip sliding = SlidingWalk();
  FootCleanupOptions options;
  options.strength = 1;
  options.max_correction = 1e9;
  const Clip out = CleanUpFootContacts(layout, sliding, options);
  const FootJoints feet = FindFeet(layout);
  ASSERT_TRUE(feet.ok());
  const std::vector<bool> contact = FootContacts(layout, sliding, options.contact_threshold);
  const int frames = sliding.num_frames;
  const std::vector<int> leg_joints[2] = {
      {sliding.skeleton.Find("UpperLeg_L"), sliding.skeleton.Find("LowerLeg_L"), sliding.skeleton.Find("Foot_L")},
      {sliding.skeleton.Find("UpperLeg_R"), sliding.skeleton.Find("LowerLeg_R"), sliding.skeleton.Find("Foot_R")}};
  int far_frames = 0, near_changed = 0;
  for (int side = 0; side < 2; ++side) {
    for (int f = 0; f < frames; ++f) {
      // Far: no contact of this foot within its fades (+1 frame for safety): release_frames
      // before this frame, ramp_frames after it.
      bool near = false;
      for (int g = std::max(0, f - options.release_frames - 1); g <= std::min(frames - 1, f + options.ramp_frames + 1); ++g)
        near = near || contact[2 * static_cast<std::size_t>(g) + side];
      for (const int j : leg_joints[side]) {
        const double d = RotationDifference(out.rotation(f, j), sliding.rotation(f, j));
        if (near) {
          near_changed += d > 1e-6;
        } else {
          ASSERT_EQ(out.rotation(f, j).coeffs(), sliding.rotation(f, j).coeffs()) << "side " << side << " frame " << f;
        }
      }
      far_frames += !near;
    }
  }
  // Joints that are no leg's hip, knee or ankle never change.
  for (int j = 0; j < sliding.num_joints(); ++j) {
    const bool leg = std::count(leg_joints[0].begin(), leg_joints[0].end(), j) + std::count(leg_joints[1].begin(), leg_joints[1].end(), j);
    if (leg) continue;
    for (int f = 0; f < frames; ++f) {
      ASSERT_EQ(out.rotation(f, j).coeffs(), sliding.rotation(f, j).coeffs()) << sliding.skeleton.names[j] << " frame " << f;
      ASSERT_EQ(out.translation(f, j), sliding.translation(f, j)) << sliding.skeleton.names[j] << " frame " << f;
    }
  }
  std::printf("%d leg-frames away from contacts (untouched), %d leg joints changed near them\n", far_frames, near_changed);
  EXPECT_GT(far_frames, frames / 8);  // the synthetic steps leave short gaps between the fades
  EXPECT_GT(near_changed, 0);
}

// At full pull a planted foot stays where it landed (the middle of the contact's first
// min_contact_frames frames) for the whole contact, while the root drifts: a real walk of the
// bundled data, its root swaying 4 cm sideways. Where the foot slid far (late in a long
// contact, the heel already up) the straightened leg cannot reach all the way back.
TEST(FootContactCleanup, APlantedFootStaysWhereItLanded) {
  const FeatureLayout& layout = testing::BundledModel().layout;
  Clip clip = testing::ExampleClip("dataset-2_walk_elderly_009.bvh");
  for (int f = 0; f < clip.num_frames; ++f)
    clip.translation(f, layout.trajectory_joint) += Vec3(4 * std::sin(2 * M_PI * 0.7 * f / clip.frame_rate), 0, 0);
  FootCleanupOptions full;
  full.strength = 1;
  full.max_correction = 1e9;
  const Clip out = CleanUpFootContacts(layout, clip, full);
  const FootJoints feet = FindFeet(layout);
  const std::vector<bool> contact = FootContacts(layout, clip, full.contact_threshold);
  const std::vector<Vec3> before = WorldPositions(clip), after = WorldPositions(out);
  const int frames = clip.num_frames, J = clip.num_joints();
  const auto at = [J](const std::vector<Vec3>& p, int f, int joint) { return p[static_cast<std::size_t>(f) * J + joint]; };
  constexpr double kNear = 10;  // cm from the landing: well within the leg's reach
  int contacts = 0, contact_frames = 0, near_frames = 0;
  double worst_near = 0, off_sum = 0, moved_sum = 0;
  for (int side = 0; side < 2; ++side) {
    const int foot = side == 0 ? feet.left : feet.right;
    for (int start = 0; start < frames;) {
      int end = start;
      while (end < frames && contact[2 * static_cast<std::size_t>(end) + side]) ++end;
      if (end - start >= full.min_contact_frames) {
        ++contacts;
        const Vec3 landed = at(before, start + (full.min_contact_frames - 1) / 2, foot);
        for (int f = start; f < end; ++f) {
          Vec3 off = at(after, f, foot) - landed, moved = at(before, f, foot) - landed;
          off.y() = moved.y() = 0;
          off_sum += off.norm();
          moved_sum += moved.norm();
          ++contact_frames;
          if (moved.norm() > kNear) continue;
          ++near_frames;
          worst_near = std::max(worst_near, off.norm());
        }
      }
      start = std::max(end, start + 1);
    }
  }
  std::printf("%d contacts: the foot within %.3f cm of where it landed in the %d frames it had slid up to %.0f cm "
              "from there; over all %d contact frames %.2f cm off on average, where it had slid %.2f cm\n",
              contacts, worst_near, near_frames, kNear, contact_frames, off_sum / contact_frames, moved_sum / contact_frames);
  ASSERT_GT(contacts, 4);
  ASSERT_GT(near_frames, 100);
  EXPECT_LE(worst_near, 0.1);
  EXPECT_LE(off_sum, 0.05 * moved_sum);
}

TEST(FootContactCleanup, EmptyClipIsReturnedUnchanged) {
  const FeatureLayout layout = SyntheticLayout();
  const Clip empty = RestClip(SyntheticSkeleton(), 0, 30);
  EXPECT_EQ(CleanUpFootContacts(layout, empty, FootCleanupOptions()).num_frames, 0);
}

// Largest frame-to-frame move of `joint` over the clip.
double MaxJointMove(const Clip& clip, int joint) {
  const std::vector<Vec3> p = WorldPositions(clip);
  const int J = clip.num_joints();
  double worst = 0;
  for (int f = 0; f + 1 < clip.num_frames; ++f)
    worst = std::max(worst, (p[static_cast<std::size_t>(f + 1) * J + joint] - p[static_cast<std::size_t>(f) * J + joint]).norm());
  return worst;
}

// The synthetic walk's stance leg is straight (knee angle exactly 0 for half the cycle). A
// knee plane taken from cross(hip->ankle, hip->knee) is zero there and follows rounding noise
// near it, which once bent the knee backwards in one frame and forwards in the next (a 20-30
// cm jump where the walk moves it 6 cm); SolveTwoBone bends it in the plane of the leg and the
// walking direction instead, and this keeps it so.
TEST(FootContactCleanup, StraightLegsDoNotFlipTheKnee) {
  const FeatureLayout layout = SyntheticLayout();
  const Clip walk = Walk();
  const Clip out = CleanUpFootContacts(layout, walk, FootCleanupOptions());
  const Skeleton& s = walk.skeleton;
  for (const char* side : {"_L", "_R"}) {
    const int hip = s.Find(std::string("UpperLeg") + side), knee = s.Find(std::string("LowerLeg") + side),
              foot = s.Find(std::string("Foot") + side);
    const double before = MaxJointMove(walk, knee), after = MaxJointMove(out, knee);
    std::printf("knee %s: largest move per frame %.2f cm before the clean-up, %.2f after\n", side, before, after);
    // The knee may move as much as the capped correction adds; a flip moved it ~30 cm.
    EXPECT_LE(after, before + FootCleanupOptions().max_correction / 2) << side;
    // The knee never ends up behind the hip-ankle line (the walk faces +Z).
    const std::vector<Vec3> p = WorldPositions(out);
    int backwards = 0;
    for (int f = 0; f < out.num_frames; ++f) {
      const Vec3 a = p[f * s.num_joints() + hip], b = p[f * s.num_joints() + knee], c = p[f * s.num_joints() + foot];
      const Vec3 on_line = a + (c - a).dot(b - a) / (c - a).squaredNorm() * (c - a);
      backwards += (b - on_line).z() < -0.5;
    }
    EXPECT_EQ(backwards, 0) << side;
  }
}

}  // namespace
}  // namespace motionstyle

namespace motionstyle {
namespace {

// Off-axis rotation of `q` about the unit axis `hinge`, in degrees: the swing part of its
// swing-twist decomposition.
double OffAxisDegrees(const Quat& q, const Vec3& hinge) {
  const Vec3 along = Vec3(q.x(), q.y(), q.z()).dot(hinge) * hinge;
  const Quat twist = Quat(q.w(), along.x(), along.y(), along.z()).normalized();
  return (q * twist.conjugate()).angularDistance(Quat::Identity()) * 180 / M_PI;
}

// The bundled model's knees are hinges (each bends about one axis); the clean-up keeps them
// so, on a real walk made to slide, while still pinning the feet.
TEST(FootContactCleanup, KneesStayHinges) {
  const FeatureLayout& layout = testing::BundledModel().layout;
  Clip clip = testing::ExampleClip("dataset-2_walk_elderly_009.bvh");
  ASSERT_GT(clip.num_frames, 60);
  const int root = layout.trajectory_joint;
  for (int f = 0; f < clip.num_frames; ++f)
    clip.translation(f, root) += Vec3(4 * std::sin(2 * M_PI * 0.7 * f / clip.frame_rate), 0, 0);
  FootCleanupOptions full;
  full.strength = 1;
  const Clip cleaned = CleanUpFootContacts(layout, clip, full);
  EXPECT_LT(FootSkating(layout, cleaned), 0.8 * FootSkating(layout, clip));
  EXPECT_LE(MaxBoneLengthError(cleaned, clip), 1e-4);
  const FootJoints feet = FindFeet(layout);
  for (int contact : {feet.left, feet.right}) {
    std::vector<int> chain;  // from the contact up to the hip, the first joint below the root
    for (int j = contact; j >= 0 && j != root; j = layout.skeleton.parents[j]) chain.push_back(j);
    ASSERT_GE(chain.size(), 3u);
    const int knee = chain[chain.size() - 2];
    const auto it = std::find(layout.rotating_joints.begin(), layout.rotating_joints.end(), knee);
    ASSERT_NE(it, layout.rotating_joints.end());
    const Vec3 hinge = Eigen::AngleAxisd(layout.reference[it - layout.rotating_joints.begin()]).axis();
    double before = 0, after = 0, bend = 0;
    for (int f = 0; f < clip.num_frames; ++f) {
      before = std::max(before, OffAxisDegrees(clip.rotation(f, knee), hinge));
      after = std::max(after, OffAxisDegrees(cleaned.rotation(f, knee), hinge));
      bend = std::max(bend, clip.rotation(f, knee).angularDistance(cleaned.rotation(f, knee)) * 180 / M_PI);
    }
    std::printf("%s: off-axis rotation at most %.3f deg before the clean-up, %.3f after; bend changed up to %.2f deg\n",
                layout.skeleton.names[knee].c_str(), before, after, bend);
    EXPECT_GT(bend, 0.5) << "the clean-up did move the knee";
    EXPECT_LE(after, before + 0.01);
  }
}

// Frames pushed one at a time through a FootCleaner of `lookahead`, as the stream does.
Clip CleanFrameByFrame(const FeatureLayout& layout, const Clip& clip, const FootCleanupOptions& options,
                       int lookahead, int* most_held = nullptr) {
  FootCleaner cleaner(layout, options, lookahead);
  std::vector<FramePose> out;
  const int joints = clip.num_joints();
  for (int f = 0; f < clip.num_frames; ++f) {
    const std::size_t row = static_cast<std::size_t>(f) * joints;
    cleaner.Push({{clip.rotations.begin() + row, clip.rotations.begin() + row + joints},
                  {clip.translations.begin() + row, clip.translations.begin() + row + joints}},
                 1.0, &out);
    if (most_held) *most_held = std::max(*most_held, f + 1 - static_cast<int>(out.size()));
  }
  cleaner.Finish(&out);
  EXPECT_EQ(static_cast<int>(out.size()), clip.num_frames);
  Clip result = clip;
  for (int f = 0; f < clip.num_frames && f < static_cast<int>(out.size()); ++f)
    for (int j = 0; j < joints; ++j) result.rotation(f, j) = out[f].rotations[j];
  return result;
}

// The streamed clean-up is the offline one when it sees the whole clip, and close to it when
// each frame waits only for a few more: frame for frame within its lookahead, never holding
// more, and the same sliding left.
TEST(FootCleaner, FrameByFrameMatchesTheWholeClip) {
  const FeatureLayout layout = SyntheticLayout();
  const Clip sliding = SlidingWalk();
  for (const FootCleanupOptions& options : {FootCleanupOptions(), [] {
         FootCleanupOptions o;
         o.strength = 1;
         o.contact_threshold = 3;
         o.smoothing_frames = 1;
         return o;
       }()}) {
    const Clip offline = CleanUpFootContacts(layout, sliding, options);
    const Clip whole = CleanFrameByFrame(layout, sliding, options, FootCleaner::kWholeClip);
    double worst = 0;
    for (std::size_t i = 0; i < offline.rotations.size(); ++i)
      worst = std::max(worst, (offline.rotations[i].coeffs() - whole.rotations[i].coeffs()).cwiseAbs().maxCoeff());
    EXPECT_EQ(worst, 0.0);  // the same code on the same frames
    for (int lookahead : {FootCleaner::MinLookahead(options), 16, 60}) {
      int held = 0;
      const Clip streamed = CleanFrameByFrame(layout, sliding, options, lookahead, &held);
      const double distance = MeanJointPositionError(layout, offline, streamed);
      std::printf("smoothing %.0f, lookahead %d: held at most %d frames, %.3f cm from the whole-clip clean-up, "
                  "skating %.1f against %.1f cm/s (uncleaned %.1f)\n", options.smoothing_frames, lookahead, held,
                  distance, FootSkating(layout, streamed), FootSkating(layout, offline), FootSkating(layout, sliding));
      EXPECT_LE(held, std::max(lookahead, FootCleaner::MinLookahead(options)));
      EXPECT_LE(distance, 1.0);
      EXPECT_LE(FootSkating(layout, streamed), 1.1 * FootSkating(layout, offline) + 1);
      EXPECT_LE(MaxBoneLengthError(streamed, sliding), 1e-4);
    }
  }
}

// What a stream holds stays bounded however long it runs.
TEST(FootCleaner, MemoryStaysBounded) {
  const FeatureLayout layout = SyntheticLayout();
  const Clip walk = SlidingWalk();
  FootCleaner cleaner(layout, FootCleanupOptions(), 8);
  std::vector<FramePose> out;
  std::size_t after_first = 0, most = 0;
  const int joints = walk.num_joints();
  for (int lap = 0; lap < 20; ++lap) {
    for (int f = 0; f < walk.num_frames; ++f) {
      const std::size_t row = static_cast<std::size_t>(f) * joints;
      cleaner.Push({{walk.rotations.begin() + row, walk.rotations.begin() + row + joints},
                    {walk.translations.begin() + row, walk.translations.begin() + row + joints}},
                   1.0, &out);
      most = std::max(most, cleaner.MemoryBytes());
    }
    out.clear();
    if (lap == 1) after_first = most;
  }
  std::printf("foot cleaner memory: %zu bytes after 2 laps, %zu after 20\n", after_first, most);
  EXPECT_LE(most, after_first + 1024);
}

}  // namespace
}  // namespace motionstyle
