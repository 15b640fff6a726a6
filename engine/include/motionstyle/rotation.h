// Rotations: Euler angles in any order <-> unit quaternion <-> exponential map.
//
// Conventions (the BVH ones): a rotation maps a vector from a joint's local frame into its
// parent's frame; Euler channels listed as "Zrotation Xrotation Yrotation" compose as
// R = Rz(z) * Rx(x) * Ry(y). Angles here are radians; bvh.h keeps the file's degrees.
#pragma once

#include <array>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace motionstyle {

using Vec3 = Eigen::Vector3d;
using Quat = Eigen::Quaterniond;

// An axis of rotation: 0 = X, 1 = Y, 2 = Z.
using EulerOrder = std::array<int, 3>;  // three distinct axes, outermost first

// Product of elemental rotations: Raxis0(angles[0]) * Raxis1(angles[1]) * Raxis2(angles[2]).
Quat QuatFromEuler(const Vec3& angles, const EulerOrder& order);

// sin(x[i]) and cos(x[i]) for i < n, batched (SLEEF's sincos, 1.0 ULP: eight to a vector call
// where the CPU has AVX-512, four with AVX2 + FMA): a value's bits do not depend on n or on
// its place in the batch. They may differ from the C library's in the last bit. A frame's
// Euler channels (ChannelPlan::DecodeFrame: the BVH reader and the stream's messages) and its
// exp maps (QuatsFromExpMaps: the decoder's output) become quaternions through it.
void SinCosMany(int n, const double* x, double* sin, double* cos);

// Angles whose QuatFromEuler is q. The middle angle lies in [-pi/2, pi/2] for Tait-Bryan
// orders; at gimbal lock any valid decomposition is returned. When `near` is given, each
// solution's equivalent closest to `near` (adding multiples of 2 pi, and the alternative
// solution of the decomposition; at gimbal lock, the split of the outer angles) is chosen, so
// angle curves stay continuous.
Vec3 EulerFromQuat(const Quat& q, const EulerOrder& order);
Vec3 EulerFromQuat(const Quat& q, const EulerOrder& order, const Vec3& near);

// EulerFromQuat of `count` rotations, each in its own order: out[i] from q[i] and order[i],
// near near[i] when `near` is given (it may be `out`: each is read before it is written).
// The same bits as one at a time, with the atan2s of all of them batched eight to a vector
// call where the CPU has AVX-512 (a BVH frame's joints: the server's reply and the BVH writer
// convert through here; 1.9x one at a time, bench/RESULTS.md).
void EulerFromQuats(int count, const Quat* q, const EulerOrder* order, const Vec3* near, Vec3* out);

// Exponential map: rotation axis times angle (radians). ExpMapFromQuat returns the vector of
// length in [0, pi]; QuatFromExpMap accepts any vector (lengths beyond pi wrap).
Vec3 ExpMapFromQuat(const Quat& q);
Quat QuatFromExpMap(const Vec3& v);

// QuatFromExpMap of `count` exp maps given as 3 * count floats (a feature pose row: the
// network's precision), with their sines and cosines batched (SinCosMany): out[i] is exactly
// QuatFromExpMap of (v[3i], v[3i + 1], v[3i + 2]).
void QuatsFromExpMaps(int count, const float* v, Quat* out);

// The exponential map of q closest to `previous` among all its equivalents
// (v + 2 pi k v/|v|, for any integer k, and the -q branch): keeps exp-maps continuous over
// time across the pi boundary.
Vec3 ContinuousExpMap(const Quat& q, const Vec3& previous);

// ContinuousExpMap along `tracks` sequences of `count` rotations at once (a clip's joints
// over its frames): sequence k is q[k * stride + f], f < count, written to out[k * stride + f];
// its frame f is the exp map closest to frame f - 1's, its frame 0 the one closest to
// previous[k]. Bit for bit what ContinuousExpMap gives one at a time, with the atan2s of all
// the sequences batched eight to a vector call where the CPU has AVX-512 (ToFeatures converts
// a message's joints through here in one call, so a one-frame message fills the lanes too).
void ContinuousExpMaps(int tracks, int count, int stride, const Quat* q, const Vec3* previous, Vec3* out);

// q or -q, whichever is closer to `previous` (same rotation; continuous for interpolation).
inline Quat QuatCloseTo(const Quat& q, const Quat& previous) { return q.dot(previous) < 0 ? Quat(-q.coeffs()) : q; }

// Rotation about `axis` (any non-zero length; normalised here) by `angle` radians; the
// identity for a zero axis.
Quat QuatFromAxisAngle(const Vec3& axis, double angle);

}  // namespace motionstyle
