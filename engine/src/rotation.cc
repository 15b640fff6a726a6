#include "motionstyle/rotation.h"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <vector>

#if defined(__SSE2__)
#include <immintrin.h>
#include <sleef.h>
#endif

// With GCC on x86-64 the batched atan2 (Atan2Many) and sine and cosine (SinCosMany) are
// compiled for AVX-512 and AVX2 as well, and the widest the CPU has is chosen at run time, as
// the row product does; elsewhere the build's own target. SLEEF's header declares its wide
// functions (and their two-vector results) only for builds that target them, so the ones used
// here are declared as it would for the run-time choice (CONST, its macro: a const return type
// in C++).
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#define MOTIONSTYLE_SLEEF_DISPATCH 1
#if !defined(__AVX512F__)
#pragma GCC push_options
#pragma GCC target("avx512f")
#ifndef Sleef___m512d_2_DEFINED
typedef struct {
  __m512d x, y;
} Sleef___m512d_2;
#define Sleef___m512d_2_DEFINED
#endif
extern "C" CONST __m512d Sleef_atan2d8_u10avx512f(__m512d, __m512d);
extern "C" CONST Sleef___m512d_2 Sleef_sincosd8_u10avx512f(__m512d);
#pragma GCC pop_options
#endif
#if !defined(__AVX__)
#pragma GCC push_options
#pragma GCC target("avx2,fma")
#ifndef Sleef___m256d_2_DEFINED
typedef struct {
  __m256d x, y;
} Sleef___m256d_2;
#define Sleef___m256d_2_DEFINED
#endif
extern "C" CONST __m256d Sleef_atan2d4_u10avx2(__m256d, __m256d);
extern "C" CONST Sleef___m256d_2 Sleef_sincosd4_u10avx2(__m256d);
#pragma GCC pop_options
#endif
#endif

namespace motionstyle {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2 * kPi;

// Below this |cos(middle angle)| the outer two Euler angles are treated as one degree of
// freedom (gimbal lock). Re-splitting them there moves the rotation by at most ~pi times this,
// far below what BVH text keeps.
constexpr double kGimbalLockCos = 1e-10;

// Below this rotation angle an exp-map's axis is numerically meaningless (the quaternion's
// vector part is dominated by rounding), so ContinuousExpMap treats it as the identity.
constexpr double kTinyAngle = 1e-12;

// Only the asserts use this, so Release builds compile it out.
[[maybe_unused]] bool IsTaitBryan(const EulerOrder& order) {
  for (int axis : order) {
    if (axis < 0 || axis > 2) return false;
  }
  return order[0] != order[1] && order[1] != order[2] && order[0] != order[2];
}

// +1 when the order is a cyclic shift of XYZ (XYZ, YZX, ZXY), -1 otherwise: the sign that turns
// the XYZ decomposition formulas into those of `order`.
double Parity(const EulerOrder& order) { return (order[1] - order[0] + 3) % 3 == 1 ? 1.0 : -1.0; }

// `angle` plus the multiple of 2 pi that brings it closest to `target`.
double WrapNear(double angle, double target) {
  // Within pi the multiple is 0 (a frame's angles move little), within 3 pi one turn (the
  // Euler decomposition's alternative, a half turn off): round's turn, but for the last bit at
  // the half-way points, without its library call in the two cases that are nearly all.
  const double gap = target - angle;
  if (std::abs(gap) < kPi) return angle;
  if (std::abs(gap) < 3 * kPi) return angle + (gap > 0 ? kTwoPi : -kTwoPi);
  return angle + kTwoPi * std::round(gap / kTwoPi);
}

// atan2(y[n], x[n]) for two pairs at once, for three, and for any number (Atan2Many). On
// x86-64, SLEEF's vectorised atan2 (1.0 ULP, as glibc's): one call of two lanes costs what one
// glibc atan2 does (bench/RESULTS.md, "Capacity: Euler angles and exp maps two to a vector
// call"), a value in a call of eight lanes (AVX-512) 0.4x a value in one of two. SLEEF's paths
// with FMA (2 lanes on AVX2, 4, 8) give a value the same bits whatever the other lanes hold
// (checked over a million pairs: bench/RESULTS.md, "A frame's Euler angles batched"), so a
// joint's angles do not depend on what they were batched with; a CPU without AVX2 takes the
// two-lane path for both. Elsewhere the C library's.
std::array<double, 2> Atan2Of2(const std::array<double, 2>& y, const std::array<double, 2>& x) {
  std::array<double, 2> out;
#if defined(__SSE2__)
  _mm_storeu_pd(out.data(), Sleef_atan2d2_u10(_mm_set_pd(y[1], y[0]), _mm_set_pd(x[1], x[0])));
#else
  for (int n = 0; n < 2; ++n) out[n] = std::atan2(y[n], x[n]);
#endif
  return out;
}

void Atan2ManyByTwo(int n, const double* y, const double* x, double* out) {
  for (int i = 0; i < n; i += 2) {
    const bool pair = i + 1 < n;
    const std::array<double, 2> two = Atan2Of2({y[i], pair ? y[i + 1] : 0.0}, {x[i], pair ? x[i + 1] : 1.0});
    out[i] = two[0];
    if (pair) out[i + 1] = two[1];
  }
}

#if defined(MOTIONSTYLE_SLEEF_DISPATCH)
#pragma GCC push_options
#pragma GCC target("avx512f")
void Atan2ManyAvx512(int n, const double* y, const double* x, double* out) {
  int i = 0;
  for (; i + 8 <= n; i += 8) _mm512_storeu_pd(out + i, Sleef_atan2d8_u10avx512f(_mm512_loadu_pd(y + i), _mm512_loadu_pd(x + i)));
  if (i < n) {  // the rest in masked lanes, atan2(0, 1) in the unused ones
    const __mmask8 rest = static_cast<__mmask8>((1u << (n - i)) - 1);
    const __m512d v = Sleef_atan2d8_u10avx512f(_mm512_maskz_loadu_pd(rest, y + i),
                                               _mm512_mask_loadu_pd(_mm512_set1_pd(1.0), rest, x + i));
    _mm512_mask_storeu_pd(out + i, rest, v);
  }
}
#pragma GCC pop_options

#pragma GCC push_options
#pragma GCC target("avx2,fma")
void Atan2ManyAvx2(int n, const double* y, const double* x, double* out) {
  int i = 0;
  for (; i + 4 <= n; i += 4) _mm256_storeu_pd(out + i, Sleef_atan2d4_u10avx2(_mm256_loadu_pd(y + i), _mm256_loadu_pd(x + i)));
  if (i < n) Atan2ManyByTwo(n - i, y + i, x + i, out + i);
}
#pragma GCC pop_options
#endif

// Chosen per call, a load and a test of what libgcc's start-up detection found
// (__builtin_cpu_supports needs no init outside constructors); the two-lane calls go through
// SLEEF's own dispatch (Sleef_atan2d2_u10), which takes its AVX2 + FMA path on the CPUs that
// have it, so a value's bits are the same on both.
void Atan2Many(int n, const double* y, const double* x, double* out) {
#if defined(MOTIONSTYLE_SLEEF_DISPATCH)
  if (__builtin_cpu_supports("avx512f")) return Atan2ManyAvx512(n, y, x, out);
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return Atan2ManyAvx2(n, y, x, out);
#endif
  Atan2ManyByTwo(n, y, x, out);
}

// sin(x[n]) and cos(x[n]) as Atan2Many does atan2: SLEEF's sincos (1.0 ULP), two lanes at a
// time, four on AVX2 + FMA, eight on AVX-512, the same bits at every width; elsewhere the C
// library's.
void SinCosManyByTwo(int n, const double* x, double* sin, double* cos) {
  for (int i = 0; i < n; i += 2) {
    const bool pair = i + 1 < n;
#if defined(__SSE2__)
    double s[2], c[2];
    const Sleef___m128d_2 v = Sleef_sincosd2_u10(_mm_set_pd(pair ? x[i + 1] : 0.0, x[i]));
    _mm_storeu_pd(s, v.x);
    _mm_storeu_pd(c, v.y);
#else
    const double s[2] = {std::sin(x[i]), pair ? std::sin(x[i + 1]) : 0.0};
    const double c[2] = {std::cos(x[i]), pair ? std::cos(x[i + 1]) : 1.0};
#endif
    sin[i] = s[0], cos[i] = c[0];
    if (pair) sin[i + 1] = s[1], cos[i + 1] = c[1];
  }
}

#if defined(MOTIONSTYLE_SLEEF_DISPATCH)
#pragma GCC push_options
#pragma GCC target("avx512f")
void SinCosManyAvx512(int n, const double* x, double* sin, double* cos) {
  for (int i = 0; i < n; i += 8) {
    const __mmask8 lanes = static_cast<__mmask8>(n - i >= 8 ? 0xff : (1u << (n - i)) - 1);
    const Sleef___m512d_2 v = Sleef_sincosd8_u10avx512f(_mm512_maskz_loadu_pd(lanes, x + i));
    _mm512_mask_storeu_pd(sin + i, lanes, v.x);
    _mm512_mask_storeu_pd(cos + i, lanes, v.y);
  }
}
#pragma GCC pop_options

#pragma GCC push_options
#pragma GCC target("avx2,fma")
void SinCosManyAvx2(int n, const double* x, double* sin, double* cos) {
  int i = 0;
  for (; i + 4 <= n; i += 4) {
    const Sleef___m256d_2 v = Sleef_sincosd4_u10avx2(_mm256_loadu_pd(x + i));
    _mm256_storeu_pd(sin + i, v.x);
    _mm256_storeu_pd(cos + i, v.y);
  }
  if (i < n) SinCosManyByTwo(n - i, x + i, sin + i, cos + i);
}
#pragma GCC pop_options
#endif

std::array<double, 3> Atan2Of3(const std::array<double, 3>& y, const std::array<double, 3>& x) {
  const std::array<double, 2> first = Atan2Of2({y[0], y[1]}, {x[0], x[1]});
  const std::array<double, 2> last = Atan2Of2({y[2], 0.0}, {x[2], 1.0});
  return {first[0], first[1], last[0]};
}

// The canonical decomposition: outer angles in [-pi, pi], middle angle in [-pi/2, pi/2].
// Following Mike Day's "Euler angles from a rotation matrix": take the first angle from the
// matrix, then the last from the matrix with the first undone, which stays exact near gimbal
// lock where both formulas for the first angle's sine and cosine go to zero. The three angles
// (first, middle, last) are atan2(y[n], x[n]); `cos_middle` is the middle angle's cosine (as
// computed, without trigonometry).
struct EulerArguments {
  std::array<double, 3> y, x;
  double cos_middle;
};

// Inlined into each caller, as the one function it replaced was (out of line the single
// conversion was 18 % slower: bench/RESULTS.md, "A frame's Euler angles batched").
[[gnu::always_inline]] inline EulerArguments CanonicalEulerArguments(const Quat& q, const EulerOrder& order) {
  const int i = order[0], j = order[1], k = order[2];
  const double s = Parity(order);
  const Eigen::Matrix3d m = q.normalized().toRotationMatrix();
  const double y = -s * m(j, k), x = m(k, k);
  // The entries of a rotation matrix are within [-1, 1], so the plain square roots cannot
  // overflow or underflow where hypot would have to guard against it.
  const double middle_cos = std::sqrt(m(i, i) * m(i, i) + m(i, j) * m(i, j));
  // Row j of Ri(-first) m, with first's sine and cosine read off y and x (no trigonometry):
  // Ri(-first) has cos(first) at (j, j) and (k, k), s sin(first) at (j, k).
  const double r = std::sqrt(x * x + y * y), c1 = r > 0 ? x / r : 1.0, s1 = r > 0 ? y / r : 0.0;
  const double rest_ji = c1 * m(j, i) + s * s1 * m(k, i), rest_jj = c1 * m(j, j) + s * s1 * m(k, j);
  return {{y, s * m(i, k), s * rest_ji}, {x, middle_cos, rest_jj}, middle_cos};
}

Vec3 CanonicalEuler(const EulerArguments& a) {
  const std::array<double, 3> angles = Atan2Of3(a.y, a.x);
  return Vec3(angles[0], angles[1], angles[2]);
}

// At gimbal lock only first - sign * last is determined (sign = -parity * sin(middle)); this
// picks the split of that combination, and its 2 pi equivalents, closest to `near`.
Vec3 LockedEulerNear(const Vec3& angles, const EulerOrder& order, const Vec3& near) {
  const double sign = -Parity(order) * std::sin(angles[1]);
  const double combined = angles[0] - sign * angles[2];
  const double near_combined = near[0] - sign * near[2];
  const double excess = WrapNear(combined, near_combined) - near_combined;
  return Vec3(near[0] + excess / 2, WrapNear(angles[1], near[1]), near[2] - sign * excess / 2);
}

Vec3 WrapEachNear(const Vec3& angles, const Vec3& near) {
  return Vec3(WrapNear(angles[0], near[0]), WrapNear(angles[1], near[1]),
              WrapNear(angles[2], near[2]));
}

// EulerFromQuat(q, order, near), given the canonical decomposition.
Vec3 EulerNear(const Vec3& canonical, double cos_middle, const EulerOrder& order, const Vec3& near) {
  if (cos_middle < kGimbalLockCos) return LockedEulerNear(canonical, order, near);

  // Ri(a) Rj(b) Rk(c) == Ri(a + pi) Rj(pi - b) Rk(c + pi) for any three distinct axes, since a
  // half turn about one axis negates the other two.
  const Vec3 a = WrapEachNear(canonical, near);
  // Each angle within a radian of `near` (nearly every frame): the alternative's outer angles
  // are then more than pi - 1 away each, so its squared distance exceeds 9 against a's 3, and
  // the comparison below would choose `a`.
  if ((a - near).cwiseAbs().maxCoeff() < 1.0) return a;
  const Vec3 alternative(canonical[0] + kPi, kPi - canonical[1], canonical[2] + kPi);
  const Vec3 b = WrapEachNear(alternative, near);
  return (a - near).squaredNorm() <= (b - near).squaredNorm() ? a : b;
}

}  // namespace

Quat QuatFromEuler(const Vec3& angles, const EulerOrder& order) {
  Quat q = Quat(Eigen::AngleAxisd(angles[0], Vec3::Unit(order[0]))) *
           Quat(Eigen::AngleAxisd(angles[1], Vec3::Unit(order[1]))) *
           Quat(Eigen::AngleAxisd(angles[2], Vec3::Unit(order[2])));
  return q.normalized();
}

void SinCosMany(int n, const double* x, double* sin, double* cos) {
#if defined(MOTIONSTYLE_SLEEF_DISPATCH)
  if (__builtin_cpu_supports("avx512f")) return SinCosManyAvx512(n, x, sin, cos);
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return SinCosManyAvx2(n, x, sin, cos);
#endif
  SinCosManyByTwo(n, x, sin, cos);
}

Vec3 EulerFromQuat(const Quat& q, const EulerOrder& order) {
  assert(IsTaitBryan(order));
  return CanonicalEuler(CanonicalEulerArguments(q, order));
}

Vec3 EulerFromQuat(const Quat& q, const EulerOrder& order, const Vec3& near) {
  assert(IsTaitBryan(order));
  const EulerArguments arguments = CanonicalEulerArguments(q, order);
  return EulerNear(CanonicalEuler(arguments), arguments.cos_middle, order, near);
}

void EulerFromQuats(int count, const Quat* q, const EulerOrder* order, const Vec3* near, Vec3* out) {
  constexpr int kBatch = 8;  // rotations per round: 24 atan2s, three calls of eight lanes
  for (int first = 0; first < count; first += kBatch) {
    const int n = std::min(kBatch, count - first);
    double y[3 * kBatch], x[3 * kBatch], angles[3 * kBatch], cos_middle[kBatch];
    for (int r = 0; r < n; ++r) {
      assert(IsTaitBryan(order[first + r]));
      const EulerArguments a = CanonicalEulerArguments(q[first + r], order[first + r]);
      for (int c = 0; c < 3; ++c) y[3 * r + c] = a.y[c], x[3 * r + c] = a.x[c];
      cos_middle[r] = a.cos_middle;
    }
    Atan2Many(3 * n, y, x, angles);
    for (int r = 0; r < n; ++r) {
      const Vec3 canonical(angles[3 * r], angles[3 * r + 1], angles[3 * r + 2]);
      out[first + r] = near ? EulerNear(canonical, cos_middle[r], order[first + r], near[first + r]) : canonical;
    }
  }
}

Vec3 ExpMapFromQuat(const Quat& q) {
  // q and -q are the same rotation; w >= 0 is the one whose angle is in [0, pi].
  const Quat unit = q.w() < 0 ? Quat(-q.coeffs()).normalized() : q.normalized();
  const double sin_half = unit.vec().norm();
  if (sin_half == 0) return Vec3::Zero();
  // atan2 keeps full precision at both ends, where acos(w) would lose it near angle 0 and
  // asin(|v|) near pi; angle / sin_half tends to 2 as both go to zero, without cancellation.
  const double angle = 2 * std::atan2(sin_half, unit.w());
  return unit.vec() * (angle / sin_half);
}

namespace {

// QuatFromExpMap of `v` given the sine and cosine of half its length (`angle`).
Quat QuatFromExpMapGiven(const Vec3& v, double angle, double sin_half, double cos_half) {
  // sin(angle / 2) / angle, by its Taylor series where the quotient would be 0 / 0; the next
  // term (angle^4 / 3840) is below double precision there.
  const double scale = angle < 1e-6 ? 0.5 - angle * angle / 48 : sin_half / angle;
  const Vec3 xyz = v * scale;
  return Quat(cos_half, xyz.x(), xyz.y(), xyz.z()).normalized();
}

}  // namespace

Quat QuatFromExpMap(const Vec3& v) {
  const double angle = v.norm(), half = angle / 2;
  double sin_half, cos_half;
  SinCosMany(1, &half, &sin_half, &cos_half);
  return QuatFromExpMapGiven(v, angle, sin_half, cos_half);
}

void QuatsFromExpMaps(int count, const float* v, Quat* out) {
  constexpr int kBatch = 16;
  double angle[kBatch], half[kBatch], sin_half[kBatch], cos_half[kBatch];
  for (int first = 0; first < count; first += kBatch) {
    const int n = std::min(kBatch, count - first);
    for (int i = 0; i < n; ++i) {
      const float* e = v + 3 * (first + i);
      angle[i] = Vec3(e[0], e[1], e[2]).norm();
      half[i] = angle[i] / 2;
    }
    SinCosMany(n, half, sin_half, cos_half);
    for (int i = 0; i < n; ++i) {
      const float* e = v + 3 * (first + i);
      out[first + i] = QuatFromExpMapGiven(Vec3(e[0], e[1], e[2]), angle[i], sin_half[i], cos_half[i]);
    }
  }
}

namespace {

// ContinuousExpMap's steps written out, so the axis and angle come from one normalisation:
// the unit quaternion's vector part with w >= 0 and its length, then (ExpMapNear) the angle
// and the equivalent closest to `previous`.
struct HalfTurn {
  Vec3 vec;
  double w, sin_half;
};

HalfTurn HalfTurnOf(const Quat& q) {
  const double scale = (q.w() < 0 ? -1.0 : 1.0) / q.norm();
  const Vec3 vec = q.vec() * scale;
  return HalfTurn{vec, q.w() * scale, vec.norm()};
}

Vec3 ExpMapNear(const HalfTurn& h, double atan2_half, const Vec3& previous) {
  const double angle = h.sin_half == 0 ? 0.0 : 2 * atan2_half;
  if (angle < kTinyAngle) {
    // The identity: zero, or a whole number of turns about any axis. Keep previous's axis.
    const double previous_length = previous.norm();
    const double turns = std::round(previous_length / kTwoPi);
    if (turns == 0) return Vec3::Zero();
    return previous * (turns * kTwoPi / previous_length);
  }
  // The equivalents are axis * t for t in angle + 2 pi Z (negative t flips the direction);
  // |axis * t - previous| is smallest for the t closest to axis . previous. Within pi of the
  // angle that is the angle itself, the common case.
  const Vec3 axis = h.vec / h.sin_half;
  const double along = axis.dot(previous);
  return axis * (std::abs(along - angle) < kPi ? angle : WrapNear(angle, along));
}

}  // namespace

Vec3 ContinuousExpMap(const Quat& q, const Vec3& previous) {
  // Atan2Of2 gives the bits Atan2Many does (above), so one quaternion gives the same exp map
  // alone as in ContinuousExpMaps' batch.
  const HalfTurn h = HalfTurnOf(q);
  return ExpMapNear(h, Atan2Of2({h.sin_half, 0.0}, {h.w, 1.0})[0], previous);
}

void ContinuousExpMaps(int tracks, int count, int stride, const Quat* q, const Vec3* previous, Vec3* out) {
  if (tracks <= 0 || count <= 0) return;
  const std::size_t n = static_cast<std::size_t>(tracks) * count;
  std::vector<HalfTurn> turns(n);
  std::vector<double> y(n), x(n), half(n);
  for (int k = 0; k < tracks; ++k)
    for (int f = 0; f < count; ++f) {
      const std::size_t i = static_cast<std::size_t>(k) * count + f;
      turns[i] = HalfTurnOf(q[static_cast<std::size_t>(k) * stride + f]);
      y[i] = turns[i].sin_half;
      x[i] = turns[i].w;
    }
  Atan2Many(static_cast<int>(n), y.data(), x.data(), half.data());
  for (int k = 0; k < tracks; ++k) {
    Vec3 before = previous[k];
    for (int f = 0; f < count; ++f) {
      const std::size_t i = static_cast<std::size_t>(k) * count + f;
      before = out[static_cast<std::size_t>(k) * stride + f] = ExpMapNear(turns[i], half[i], before);
    }
  }
}

Quat QuatFromAxisAngle(const Vec3& axis, double angle) {
  const double length = axis.norm();
  if (length == 0) return Quat::Identity();
  return Quat(Eigen::AngleAxisd(angle, axis / length)).normalized();
}

}  // namespace motionstyle
