#include "motionstyle/rotation.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace motionstyle {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180;

struct NamedOrder {
  std::string name;
  EulerOrder order;
};

const std::vector<NamedOrder>& AllOrders() {
  static const std::vector<NamedOrder> orders = {
      {"XYZ", {0, 1, 2}}, {"XZY", {0, 2, 1}}, {"YXZ", {1, 0, 2}},
      {"YZX", {1, 2, 0}}, {"ZXY", {2, 0, 1}}, {"ZYX", {2, 1, 0}}};
  return orders;
}

// Same rotation: q and -q are equal here.
::testing::AssertionResult SameRotation(const Quat& a, const Quat& b, double tolerance = 1e-12) {
  const double distance = a.angularDistance(b);
  if (distance <= tolerance) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "rotations differ by " << distance << " rad: (" << a.coeffs().transpose() << ") vs ("
         << b.coeffs().transpose() << ")";
}

Quat RandomQuat(std::mt19937& rng) {
  std::normal_distribution<double> normal;
  Quat q(normal(rng), normal(rng), normal(rng), normal(rng));
  return q.normalized();
}

TEST(RotationTest, QuatFromEulerComposesInFileOrder) {
  const Vec3 angles(0.3, -1.1, 2.5);
  const Quat z(Eigen::AngleAxisd(angles[0], Vec3::UnitZ()));
  const Quat x(Eigen::AngleAxisd(angles[1], Vec3::UnitX()));
  const Quat y(Eigen::AngleAxisd(angles[2], Vec3::UnitY()));
  const Quat zxy = QuatFromEuler(angles, {2, 0, 1});
  EXPECT_TRUE(SameRotation(zxy, z * x * y));
  const Eigen::Matrix3d matrix = z.toRotationMatrix() * x.toRotationMatrix() * y.toRotationMatrix();
  EXPECT_TRUE(zxy.toRotationMatrix().isApprox(matrix, 1e-14));
  EXPECT_NEAR(zxy.norm(), 1, 1e-15);
}

TEST(RotationTest, QuatFromEulerMapsLocalIntoParent) {
  // A quarter turn about Z takes the local X axis to the parent's Y axis.
  const Quat q = QuatFromEuler(Vec3(90 * kDeg, 0, 0), {2, 0, 1});
  EXPECT_TRUE((q * Vec3::UnitX()).isApprox(Vec3::UnitY(), 1e-15));
}

TEST(RotationTest, EulerRoundTripsForAllOrders) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> outer(-kPi + 1e-6, kPi - 1e-6);
  std::uniform_real_distribution<double> middle(-kPi / 2 + 1e-3, kPi / 2 - 1e-3);
  for (const NamedOrder& o : AllOrders()) {
    for (int trial = 0; trial < 1000; ++trial) {
      const Vec3 angles(outer(rng), middle(rng), outer(rng));
      const Vec3 back = EulerFromQuat(QuatFromEuler(angles, o.order), o.order);
      ASSERT_TRUE(back.isApprox(angles, 1e-9))
          << o.name << ": " << angles.transpose() << " came back as " << back.transpose();
    }
  }
}

TEST(RotationTest, EulerFromQuatReproducesAnyRotation) {
  std::mt19937 rng(2);
  for (const NamedOrder& o : AllOrders()) {
    for (int trial = 0; trial < 1000; ++trial) {
      const Quat q = RandomQuat(rng);
      const Vec3 angles = EulerFromQuat(q, o.order);
      ASSERT_TRUE(SameRotation(QuatFromEuler(angles, o.order), q)) << o.name;
      EXPECT_LE(std::abs(angles[0]), kPi);
      EXPECT_LE(std::abs(angles[1]), kPi / 2);
      EXPECT_LE(std::abs(angles[2]), kPi);
    }
  }
}

TEST(RotationTest, EulerFromQuatAtGimbalLockStillReproducesTheRotation) {
  for (const NamedOrder& o : AllOrders()) {
    for (double middle : {kPi / 2, -kPi / 2}) {
      const Quat q = QuatFromEuler(Vec3(0.7, middle, -0.4), o.order);
      EXPECT_TRUE(SameRotation(QuatFromEuler(EulerFromQuat(q, o.order), o.order), q, 1e-9))
          << o.name << " middle " << middle;
    }
  }
}

TEST(RotationTest, EulerNearPicksTheSplitClosestToNearAtGimbalLock) {
  // At lock only one combination of the outer angles is determined; given the angles that
  // built the rotation as `near`, those exact angles are the closest valid answer.
  for (const NamedOrder& o : AllOrders()) {
    for (double middle : {kPi / 2, -kPi / 2}) {
      const Vec3 angles(0.7, middle, -0.4);
      const Quat q = QuatFromEuler(angles, o.order);
      const Vec3 near = EulerFromQuat(q, o.order, angles);
      EXPECT_TRUE(near.isApprox(angles, 1e-7)) << o.name << ": " << near.transpose();
      // And a near slightly off still gets a valid decomposition close to it.
      const Vec3 off = angles + Vec3(0.05, 0.01, 0.02);
      const Vec3 result = EulerFromQuat(q, o.order, off);
      EXPECT_TRUE(SameRotation(QuatFromEuler(result, o.order), q, 1e-9)) << o.name;
      EXPECT_LT((result - off).norm(), 0.06) << o.name << ": " << result.transpose();
    }
  }
}

TEST(RotationTest, EulerNearIsContinuousAcross180Degrees) {
  for (const NamedOrder& o : AllOrders()) {
    Vec3 previous = Vec3(170 * kDeg, 20 * kDeg, -175 * kDeg);
    for (double t = 170; t <= 190; t += 0.5) {
      // First angle rises through +180, last falls through -180.
      const Vec3 angles(t * kDeg, 20 * kDeg, (-175 - (t - 170)) * kDeg);
      const Vec3 result = EulerFromQuat(QuatFromEuler(angles, o.order), o.order, previous);
      ASSERT_TRUE(result.isApprox(angles, 1e-9))
          << o.name << " at " << t << ": " << result.transpose() / kDeg;
      previous = result;
    }
  }
}

TEST(RotationTest, EulerNearFollowsTheMiddleAnglePast90Degrees) {
  // Past 90 degrees the canonical decomposition switches to the other solution (outer angles
  // jump by 180); `near` keeps the curve that was being followed.
  for (const NamedOrder& o : AllOrders()) {
    Vec3 previous(10 * kDeg, 80 * kDeg, 20 * kDeg);
    for (double t = 80; t <= 100; t += 0.5) {
      if (std::abs(t - 90) < 1e-9) continue;  // gimbal lock: any split is right there
      const Vec3 angles(10 * kDeg, t * kDeg, 20 * kDeg);
      const Quat q = QuatFromEuler(angles, o.order);
      const Vec3 result = EulerFromQuat(q, o.order, previous);
      ASSERT_TRUE(result.isApprox(angles, 1e-6))
          << o.name << " at " << t << ": " << result.transpose() / kDeg;
      if (t > 90) {
        EXPECT_GT((EulerFromQuat(q, o.order) - angles).norm(), 1) << "canonical should jump";
      }
      previous = result;
    }
  }
}

TEST(RotationTest, EulerNearAddsWholeTurns) {
  const EulerOrder zxy = {2, 0, 1};
  const Vec3 angles(0.5, 0.2, -0.3);
  const Vec3 near = angles + Vec3(4 * kPi, -2 * kPi, 2 * kPi);
  const Vec3 result = EulerFromQuat(QuatFromEuler(angles, zxy), zxy, near);
  EXPECT_TRUE(result.isApprox(near, 1e-12)) << result.transpose();
}

TEST(RotationTest, ExpMapOfIdentityIsZero) {
  EXPECT_EQ(ExpMapFromQuat(Quat::Identity()), Vec3::Zero());
  EXPECT_EQ(ExpMapFromQuat(Quat(-1, 0, 0, 0)), Vec3::Zero());
  const Quat q = QuatFromExpMap(Vec3::Zero());
  EXPECT_EQ(q.coeffs(), Quat::Identity().coeffs());
}

TEST(RotationTest, ExpMapOfTinyAngleKeepsFullPrecision) {
  const Vec3 axis = Vec3(1, -2, 0.5).normalized();
  const Vec3 v = axis * 1e-12;
  const Quat q = QuatFromExpMap(v);
  EXPECT_NEAR(q.w(), 1, 1e-16);
  EXPECT_TRUE(q.vec().isApprox(axis * 0.5e-12, 1e-12)) << q.vec().transpose();
  EXPECT_TRUE(ExpMapFromQuat(q).isApprox(v, 1e-12)) << ExpMapFromQuat(q).transpose();
  // Built directly, without going through QuatFromExpMap.
  const Quat direct(Eigen::AngleAxisd(1e-12, axis));
  EXPECT_TRUE(ExpMapFromQuat(direct).isApprox(v, 1e-10));
}

TEST(RotationTest, ExpMapNearPi) {
  const Vec3 axis = Vec3(0.3, 0.9, -0.2).normalized();
  const Quat almost(Eigen::AngleAxisd(kPi - 1e-9, axis));
  EXPECT_TRUE(ExpMapFromQuat(almost).isApprox(axis * (kPi - 1e-9), 1e-13))
      << (ExpMapFromQuat(almost) - axis * (kPi - 1e-9)).transpose();

  const Quat half_turn(0, axis.x(), axis.y(), axis.z());  // exactly pi
  const Vec3 v = ExpMapFromQuat(half_turn);
  EXPECT_NEAR(v.norm(), kPi, 1e-15);
  EXPECT_NEAR(std::abs(v.normalized().dot(axis)), 1, 1e-15);
  EXPECT_TRUE(SameRotation(QuatFromExpMap(v), half_turn));

  // Just past pi the shorter way is about the opposite axis.
  const Quat past(Eigen::AngleAxisd(kPi + 1e-9, axis));
  EXPECT_TRUE(ExpMapFromQuat(past).isApprox(-axis * (kPi - 1e-9), 1e-13));
}

TEST(RotationTest, ExpMapLengthIsAtMostPiAndRoundTrips) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 10000; ++trial) {
    const Quat q = RandomQuat(rng);
    const Vec3 v = ExpMapFromQuat(q);
    ASSERT_LE(v.norm(), kPi + 1e-15);
    const Quat back = QuatFromExpMap(v);
    ASSERT_NEAR(back.norm(), 1, 1e-15);
    ASSERT_NEAR(std::abs(back.dot(q)), 1, 1e-14) << q.coeffs().transpose();
  }
}

TEST(RotationTest, QuatFromExpMapWrapsLongVectors) {
  const Vec3 axis = Vec3(1, 1, 0).normalized();
  EXPECT_TRUE(SameRotation(QuatFromExpMap(axis * (2 * kPi + 0.1)), QuatFromExpMap(axis * 0.1)));
  EXPECT_TRUE(SameRotation(QuatFromExpMap(axis * 5), QuatFromExpMap(-axis * (2 * kPi - 5))));
}

TEST(RotationTest, ContinuousExpMapIsContinuousAcrossPi) {
  const Vec3 axis = Vec3(0.2, -0.5, 0.8).normalized();
  Vec3 previous = ExpMapFromQuat(QuatFromAxisAngle(axis, 170 * kDeg));
  Vec3 previous_plain = previous;
  double largest_plain_jump = 0;
  for (double degrees = 170; degrees <= 190 + 1e-9; degrees += 0.25) {
    const Quat q = QuatFromAxisAngle(axis, degrees * kDeg);
    const Vec3 v = ContinuousExpMap(q, previous);
    ASSERT_LT((v - previous).norm(), 3 * kDeg) << "jump at " << degrees << " degrees";
    ASSERT_TRUE(v.isApprox(axis * degrees * kDeg, 1e-12)) << degrees;
    ASSERT_TRUE(SameRotation(QuatFromExpMap(v), q));
    const Vec3 plain = ExpMapFromQuat(q);
    largest_plain_jump = std::max(largest_plain_jump, (plain - previous_plain).norm());
    previous = v;
    previous_plain = plain;
  }
  EXPECT_GT(largest_plain_jump, 300 * kDeg) << "the plain exp-map should flip at pi";
}

TEST(RotationTest, ContinuousExpMapTakesNegativeTurns) {
  const Vec3 axis = Vec3::UnitZ();
  // 0.5 rad about +Z is also 2 pi - 0.5 about -Z, which is next to `previous`.
  const Vec3 previous = -axis * (2 * kPi - 0.6);
  const Vec3 v = ContinuousExpMap(QuatFromAxisAngle(axis, 0.5), previous);
  EXPECT_TRUE(v.isApprox(-axis * (2 * kPi - 0.5), 1e-12)) << v.transpose();
}

TEST(RotationTest, ContinuousExpMapOfIdentityKeepsPreviousAxis) {
  EXPECT_EQ(ContinuousExpMap(Quat::Identity(), Vec3::Zero()), Vec3::Zero());
  EXPECT_EQ(ContinuousExpMap(Quat::Identity(), Vec3(0.1, 0.2, 0.3)), Vec3::Zero());
  const Vec3 previous = Vec3(1, 2, 2).normalized() * (2 * kPi - 0.01);
  const Vec3 v = ContinuousExpMap(Quat::Identity(), previous);
  EXPECT_TRUE(v.isApprox(previous.normalized() * 2 * kPi, 1e-12)) << v.transpose();
  // A rotation too small to have a meaningful axis behaves the same.
  const Quat tiny = QuatFromExpMap(Vec3(1e-14, 0, 0));
  EXPECT_TRUE(ContinuousExpMap(tiny, previous).isApprox(previous.normalized() * 2 * kPi, 1e-12));
}

TEST(RotationTest, ContinuousExpMapSweepThroughAFullTurn) {
  // 350 -> 370 degrees passes the identity: the curve keeps growing along the axis.
  const Vec3 axis = Vec3(-0.6, 0.0, 0.8);
  Vec3 previous = ContinuousExpMap(QuatFromAxisAngle(axis, 350 * kDeg), axis * 350 * kDeg);
  for (double degrees = 350; degrees <= 370 + 1e-9; degrees += 0.5) {
    const Vec3 v = ContinuousExpMap(QuatFromAxisAngle(axis, degrees * kDeg), previous);
    ASSERT_TRUE(v.isApprox(axis * degrees * kDeg, 1e-9)) << degrees << ": " << v.transpose();
    previous = v;
  }
}

TEST(RotationTest, ContinuousExpMapsAlongFramesIsContinuousExpMapOneAtATime) {
  // Joints turning past pi, through the identity and back, with rounding-level noise: the
  // batched form (all the sequences' atan2s together, eight to a vector call) must give
  // exactly the one-at-a-time values, for any number of sequences and frames, whatever lane
  // a value falls in.
  std::mt19937 random(7);
  std::normal_distribution<double> noise(0.0, 1e-3);
  const Vec3 axis = Vec3(0.3, -0.8, 0.5).normalized();
  std::vector<Quat> q;
  for (int f = 0; f < 41; ++f) {
    const double angle = (f < 20 ? 170.0 + 3.0 * f : 230.0 - 12.0 * (f - 20)) * kDeg;
    q.push_back(QuatFromAxisAngle(axis + Vec3(noise(random), noise(random), noise(random)), angle));
  }
  q[30] = Quat::Identity();
  const std::vector<Vec3> starts = {Vec3(0.1, -0.2, 0.3), Vec3(-2.9, 0.4, 0.2), Vec3::Zero()};
  // Sequence k starts k * 5 frames into q, so the tracks differ; a stride of 41 leaves gaps.
  constexpr int kStride = 41;
  for (int tracks : {1, 2, 3})
    for (int count : {0, 1, 2, 7, 26, 31}) {
      std::vector<Quat> in(tracks * kStride, Quat::Identity());
      for (int k = 0; k < tracks; ++k)
        for (int f = 0; f < count; ++f) in[k * kStride + f] = q[k * 5 + f];
      std::vector<Vec3> batched(tracks * kStride, Vec3::Constant(-7));
      ContinuousExpMaps(tracks, count, kStride, in.data(), starts.data(), batched.data());
      for (int k = 0; k < tracks; ++k) {
        Vec3 previous = starts[k];
        for (int f = 0; f < count; ++f) {
          const Vec3 one = ContinuousExpMap(in[k * kStride + f], previous);
          ASSERT_EQ(batched[k * kStride + f], one) << "track " << k << " frame " << f << " of " << count;
          previous = one;
        }
        for (int f = count; f < kStride; ++f) ASSERT_EQ(batched[k * kStride + f], Vec3::Constant(-7)) << "gap written";
      }
    }
}

TEST(RotationTest, EulerFromQuatsIsEulerFromQuatOneAtATime) {
  // A frame's joints in mixed orders, with and without `near` (in place, as the BVH writer
  // calls it), gimbal lock among them: the batched form (eight rotations' atan2s to a vector
  // call) must give exactly the one-at-a-time values, whatever the count and lane.
  std::mt19937 random(11);
  std::normal_distribution<double> noise(0.0, 0.3);
  const int kMost = 27;
  std::vector<Quat> q;
  std::vector<EulerOrder> orders;
  std::vector<Vec3> near;
  for (int i = 0; i < kMost; ++i) {
    orders.push_back(AllOrders()[i % AllOrders().size()].order);
    q.push_back(i == 5 ? QuatFromEuler(Vec3(0.4, kPi / 2, -0.7), orders.back()) : RandomQuat(random));
    near.push_back(EulerFromQuat(q.back(), orders.back()) + Vec3(noise(random), noise(random), 2 * kPi + noise(random)));
  }
  for (int count : {0, 1, 2, 3, 7, 8, 9, 16, 17, kMost}) {
    std::vector<Vec3> canonical(count), continuous(near.begin(), near.begin() + count);
    EulerFromQuats(count, q.data(), orders.data(), nullptr, canonical.data());
    EulerFromQuats(count, q.data(), orders.data(), continuous.data(), continuous.data());
    for (int i = 0; i < count; ++i) {
      ASSERT_EQ(canonical[i], EulerFromQuat(q[i], orders[i])) << "rotation " << i << " of " << count;
      ASSERT_EQ(continuous[i], EulerFromQuat(q[i], orders[i], near[i])) << "rotation " << i << " of " << count;
    }
  }
}

TEST(RotationTest, SinCosManyIsTheSameAtEveryCountAndLane) {
  // Batched (up to eight lanes), a value's sine and cosine must not depend on how many were
  // batched or where it sat, and stay within an ulp or two of the C library's.
  std::mt19937 random(5);
  std::uniform_real_distribution<double> angle(-4 * kPi, 4 * kPi);
  std::vector<double> x = {0.0, -0.0, 1e-300, kPi / 2, -kPi, 1e-9};
  while (x.size() < 40) x.push_back(angle(random));
  std::vector<double> sin(x.size()), cos(x.size());
  SinCosMany(static_cast<int>(x.size()), x.data(), sin.data(), cos.data());
  for (std::size_t i = 0; i < x.size(); ++i) {
    EXPECT_NEAR(sin[i], std::sin(x[i]), 4e-16 * std::max(1.0, std::abs(std::sin(x[i])))) << x[i];
    EXPECT_NEAR(cos[i], std::cos(x[i]), 4e-16) << x[i];
  }
  for (int count : {1, 2, 3, 4, 5, 7, 8, 9, 15, 17}) {
    for (int start : {0, 1, 3, 6, 11}) {
      double s[17], c[17];
      SinCosMany(count, x.data() + start, s, c);
      for (int i = 0; i < count; ++i) {
        ASSERT_EQ(s[i], sin[start + i]) << "value " << start + i << " in a batch of " << count;
        ASSERT_EQ(c[i], cos[start + i]) << "value " << start + i << " in a batch of " << count;
      }
    }
  }
}

TEST(RotationTest, QuatsFromExpMapsIsQuatFromExpMapOneAtATime) {
  // A pose row's exp maps converted together (sines and cosines batched) must give exactly
  // what each gives alone, past a batch of 16, near zero (the series) and past pi.
  std::mt19937 random(9);
  std::normal_distribution<double> noise(0.0, 1.5);
  std::vector<float> v;
  for (int i = 0; i < 37; ++i)
    for (int c = 0; c < 3; ++c) v.push_back(static_cast<float>(i == 3 ? 1e-8 * (c + 1) : i == 4 ? 0.0 : noise(random)));
  for (int count : {0, 1, 2, 15, 16, 17, 37}) {
    std::vector<Quat> batch(count);
    QuatsFromExpMaps(count, v.data(), batch.data());
    for (int i = 0; i < count; ++i) {
      const Vec3 one(v[3 * i], v[3 * i + 1], v[3 * i + 2]);
      ASSERT_EQ(batch[i].coeffs(), QuatFromExpMap(one).coeffs()) << "exp map " << i << " of " << count;
    }
  }
}

TEST(RotationTest, QuatCloseToPicksTheNearerSign) {
  const Quat q = QuatFromAxisAngle(Vec3::UnitY(), 0.4);
  const Quat minus(-q.coeffs());
  EXPECT_EQ(QuatCloseTo(q, Quat::Identity()).coeffs(), q.coeffs());
  EXPECT_EQ(QuatCloseTo(minus, Quat::Identity()).coeffs(), q.coeffs());
  EXPECT_EQ(QuatCloseTo(q, Quat(-1, 0, 0, 0)).coeffs(), minus.coeffs());
}

TEST(RotationTest, QuatFromAxisAngleNormalisesTheAxis) {
  const Quat q = QuatFromAxisAngle(Vec3(0, 0, 5), kPi / 2);
  EXPECT_NEAR(q.norm(), 1, 1e-15);
  EXPECT_TRUE((q * Vec3::UnitX()).isApprox(Vec3::UnitY(), 1e-15));
  EXPECT_EQ(QuatFromAxisAngle(Vec3::Zero(), 1.0).coeffs(), Quat::Identity().coeffs());
}

}  // namespace
}  // namespace motionstyle
