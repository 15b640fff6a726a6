// Eight rotations or vectors at once, one per lane: the frames of a clip that retargeting
// turns together. Each component is an Eigen array of eight doubles, which the compiler keeps
// in vector registers (one AVX-512 register, two AVX ones), so the per-frame quaternion
// arithmetic of retarget.cc runs eight frames for the price of about one.
//
// Internal to the engine. Every operation is forced inline (EIGEN_ALWAYS_INLINE): called,
// each would pass its eight-lane values through memory. The formulas are Eigen's (Quaternion::operator*, _transformVector)
// written per component; results agree with Eigen's to rounding, not bit for bit.
#pragma once

#include <Eigen/Core>

#include "motionstyle/rotation.h"

// Eigen's packet sqrt for AVX-512 reads an _mm512_undefined_pd(), which GCC 12 reports as
// uninitialized once inlined here (GCC bug 105593, the one CMakeLists.txt names): nothing of
// ours, so that one warning is off for these functions.
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ < 13
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif

namespace motionstyle::pack {

constexpr int kLanes = 8;
using Lanes = Eigen::Array<double, kLanes, 1>;
using Mask = Eigen::Array<bool, kLanes, 1>;

struct Vec3Pack {
  Lanes x, y, z;

  static Vec3Pack All(const Vec3& v) { return {Lanes::Constant(v.x()), Lanes::Constant(v.y()), Lanes::Constant(v.z())}; }
  void Set(int lane, const Vec3& v) { x[lane] = v.x(), y[lane] = v.y(), z[lane] = v.z(); }
  Vec3 Get(int lane) const { return {x[lane], y[lane], z[lane]}; }
  Lanes SquaredNorm() const { return x * x + y * y + z * z; }
};

EIGEN_ALWAYS_INLINE Vec3Pack operator+(const Vec3Pack& a, const Vec3Pack& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
EIGEN_ALWAYS_INLINE Vec3Pack operator-(const Vec3Pack& a, const Vec3Pack& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
EIGEN_ALWAYS_INLINE Vec3Pack Cross(const Vec3Pack& a, const Vec3Pack& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
EIGEN_ALWAYS_INLINE Lanes Dot(const Vec3Pack& a, const Vec3Pack& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }

struct QuatPack {
  Lanes w, x, y, z;

  static QuatPack All(const Quat& q) {
    return {Lanes::Constant(q.w()), Lanes::Constant(q.x()), Lanes::Constant(q.y()), Lanes::Constant(q.z())};
  }
  void Set(int lane, const Quat& q) { w[lane] = q.w(), x[lane] = q.x(), y[lane] = q.y(), z[lane] = q.z(); }
  Quat Get(int lane) const { return Quat(w[lane], x[lane], y[lane], z[lane]); }
  QuatPack Conjugate() const { return {w, -x, -y, -z}; }
  Lanes Dot(const QuatPack& o) const { return w * o.w + x * o.x + y * o.y + z * o.z; }
  QuatPack Normalized() const {
    const Lanes inv = (w * w + x * x + y * y + z * z).rsqrt();
    return {w * inv, x * inv, y * inv, z * inv};
  }
};

EIGEN_ALWAYS_INLINE QuatPack operator*(const QuatPack& a, const QuatPack& b) {
  return {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
          a.w * b.y + a.y * b.w + a.z * b.x - a.x * b.z, a.w * b.z + a.z * b.w + a.x * b.y - a.y * b.x};
}

// q applied to v (Eigen's _transformVector: v + 2w (q x v) + q x (2 q x v)).
EIGEN_ALWAYS_INLINE Vec3Pack operator*(const QuatPack& q, const Vec3Pack& v) {
  const Vec3Pack qv{q.x, q.y, q.z};
  Vec3Pack uv = Cross(qv, v);
  uv = {uv.x + uv.x, uv.y + uv.y, uv.z + uv.z};
  const Vec3Pack c = Cross(qv, uv);
  return {v.x + q.w * uv.x + c.x, v.y + q.w * uv.y + c.y, v.z + q.w * uv.z + c.z};
}

// Per lane: `a` where `m`, else `b`.
EIGEN_ALWAYS_INLINE QuatPack Select(const Mask& m, const QuatPack& a, const QuatPack& b) {
  return {m.select(a.w, b.w), m.select(a.x, b.x), m.select(a.y, b.y), m.select(a.z, b.z)};
}

// q or -q, whichever is on `near`'s side (the same rotation; for interpolating).
EIGEN_ALWAYS_INLINE QuatPack CloseTo(const QuatPack& q, const QuatPack& near) {
  const Lanes sign = (q.Dot(near) < 0).select(Lanes::Constant(-1), Lanes::Constant(1));
  return {q.w * sign, q.x * sign, q.y * sign, q.z * sign};
}

// Normalised linear interpolation from a to b (on a's side) by t per lane; exactly a where t
// is 0.
EIGEN_ALWAYS_INLINE QuatPack Nlerp(const QuatPack& a, const QuatPack& b, const Lanes& t) {
  const QuatPack c = CloseTo(b, a);
  const Lanes s = 1 - t;
  const QuatPack mixed = QuatPack{s * a.w + t * c.w, s * a.x + t * c.x, s * a.y + t * c.y, s * a.z + t * c.z}.Normalized();
  return Select(t == 0, a, mixed);
}

// The least rotation taking direction a to direction b, per lane (neither zero): Eigen's
// FromTwoVectors for the lanes where the two are nearly opposite (the axis is then a choice).
EIGEN_ALWAYS_INLINE QuatPack LeastRotation(const Vec3Pack& a, const Vec3Pack& b) {
  const Lanes ab = (a.SquaredNorm() * b.SquaredNorm()).sqrt();
  const Lanes w = ab + Dot(a, b);
  const Vec3Pack axis = Cross(a, b);
  const Lanes inv = (w * w + axis.SquaredNorm()).rsqrt();
  QuatPack q{w * inv, axis.x * inv, axis.y * inv, axis.z * inv};
  const Mask opposite = w < 1e-6 * ab;
  if (opposite.any())
    for (int lane = 0; lane < kLanes; ++lane)
      if (opposite[lane]) q.Set(lane, Quat::FromTwoVectors(a.Get(lane), b.Get(lane)));
  return q;
}

}  // namespace motionstyle::pack

#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ < 13
#pragma GCC diagnostic pop
#endif
