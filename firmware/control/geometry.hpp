// Small SO(3) helpers of the control loop (rotation between vectors, re-orthonormalisation,
// finiteness checks).
#pragma once

#include "core/lie.hpp"

#include <cmath>

namespace gimbal::control {

/// Shortest rotation taking unit vector a to unit vector b (R a = b); for a = -b a half turn
/// about an axis perpendicular to a.
template <typename S> inline Mat3<S> rotation_between(const Vec3<S>& a, const Vec3<S>& b) {
  const Vec3<S> c = a.cross(b);
  const S d = a.dot(b);
  if (d < S(-0.999999)) {
    Vec3<S> e = Vec3<S>::Zero();
    int least = 0;
    a.cwiseAbs().minCoeff(&least);
    e(least) = S(1);
    const Vec3<S> axis = a.cross(e).normalized();
    return S(2) * axis * axis.transpose() - Mat3<S>::Identity();
  }
  // Rodrigues with sin = |c|, cos = d: I + hat(c) + hat(c)^2 / (1 + d).
  const Mat3<S> C = so3::hat<S>(c);
  return Mat3<S>::Identity() + C + C * C / (S(1) + d);
}

/// Below this |z - 1| the reciprocal square root of a squared norm z is one Newton step from 1,
/// (3 - z) / 2, within 3/8 (z - 1)^2: 3.8e-17 in double, 3.8e-9 in float, under half an ulp.
template <typename S> struct NearUnit;
template <> struct NearUnit<float> {
  static constexpr float value = 1e-4f;
};
template <> struct NearUnit<double> {
  static constexpr double value = 1e-8;
};

/// The factor that normalises a vector of squared norm z: near 1 (a vector that round-off moved
/// off the unit sphere) by one Newton step from 1, with no square root or division; else
/// 1 / sqrt(z) exactly, and 1 for z = 0 (a zero vector stays as it is, as Eigen's normalized()).
template <typename S> inline S unit_scale(S z) {
  const S d = z - S(1);
  if (std::abs(d) < NearUnit<S>::value) return S(1) - S(0.5) * d;
  return z > S(0) ? S(1) / std::sqrt(z) : S(1);
}

/// Re-orthonormalises a rotation that drifted by round-off (Gram-Schmidt on the columns). Each
/// tick's product of rotations drifts by an ulp or so: the normalisations then take the Newton
/// step of unit_scale, and a far-off matrix gets the exact one.
template <typename S> inline void orthonormalize(Mat3<S>& R) {
  const Vec3<S> x = R.col(0) * unit_scale<S>(R.col(0).squaredNorm());
  Vec3<S> y = R.col(1) - x * x.dot(R.col(1));
  y *= unit_scale<S>(y.squaredNorm());
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = x.cross(y);
}

/// Below this a filter state (a rate, an acceleration) is zero, physically and numerically: far
/// below any sensor's resolution, and high enough that the lever arm's products of up to three
/// states with Jacobian entries that are round-off residues (1e-17 in double, 1e-8 in float) stay
/// normal (float at 1e-10 still left 2.6 % of a still joint's ticks underflowing, 1e-7 none:
/// ControllerTest.AStillJointLeavesNoSubnormalState).
template <typename S> struct TinyState;
template <> struct TinyState<float> {
  static constexpr float value = 1e-7f;
};
template <> struct TinyState<double> {
  static constexpr double value = 1e-30;
};

/// Sets the entries below TinyState in magnitude to zero. A filter state that decays toward a
/// constant input (a still joint's rate: the encoder's difference is exactly 0) reaches the
/// subnormal range within seconds, and every operation on a subnormal costs about a hundred
/// cycles on x86 (the closed-loop tick ran 1.6x slower, docs/performance.md); no physical
/// quantity of the loop is that small.
template <typename S, int R> inline void flush_tiny(Eigen::Matrix<S, R, 1>& x) {
  for (int i = 0; i < R; ++i)
    if (std::abs(x(i)) < TinyState<S>::value) x(i) = S(0);
}

template <typename S> inline bool finite3(const Vec3<S>& v) {
  return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z());
}

}  // namespace gimbal::control
