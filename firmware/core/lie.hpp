// Lie groups SO(3) and SE(3) for the rigid-body core.
//
// Conventions (docs/math.md): twist V = [omega; v], wrench F = [moment; force],
// Ad_g = [[R, 0], [hat(p) R, R]], ad_V = [[hat(omega), 0], [hat(v), hat(omega)]].
// Freestanding: fixed-size Eigen only, no heap, no exceptions, templated on the scalar.
#pragma once

#include "sincos.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>

namespace gimbal {

template <typename S> using Vec3 = Eigen::Matrix<S, 3, 1>;
template <typename S> using Vec4 = Eigen::Matrix<S, 4, 1>;
template <typename S> using Vec6 = Eigen::Matrix<S, 6, 1>;
template <typename S> using Mat3 = Eigen::Matrix<S, 3, 3>;
template <typename S> using Mat4 = Eigen::Matrix<S, 4, 4>;
template <typename S> using Mat6 = Eigen::Matrix<S, 6, 6>;

/// Angle below which series expansions replace the closed forms that cancel
/// catastrophically (t - sin t, 1 - cos t, ...). Chosen so both branches are
/// accurate to a few ulp of the scalar (docs/math.md, "Numerics").
template <typename S> struct LieThresholds;
/// log_short: so3::log near the identity takes asin(s)/s to s^6 below this sin^2 of the angle
/// (the rest, 0.031 sin^8, is below 3e-18 in double and 3e-10 in float: under an ulp).
template <> struct LieThresholds<double> {
  static constexpr double series = 0.5;     // [rad]
  static constexpr double tiny = 1e-8;      // [rad] sin(t)/t and friends
  static constexpr double log_short = 1e-4;
};
template <> struct LieThresholds<float> {
  static constexpr float series = 1.5f;     // [rad]
  static constexpr float tiny = 1e-3f;      // [rad]
  static constexpr float log_short = 1e-2f;
};

namespace detail {
// Horner evaluation of sum_k c[k] x^k for x = t^2.
template <typename S, std::size_t K> inline S poly(const S (&c)[K], S x) {
  S r = c[K - 1];
  for (std::size_t k = K - 1; k-- > 0;) r = r * x + c[k];
  return r;
}
// A = sin t / t
template <typename S> inline S sinc(S t) {
  if (std::abs(t) < LieThresholds<S>::tiny) return S(1) - t * t / S(6);
  return gimbal::sin<S>(t) / t;
}
// B = (1 - cos t) / t^2 = (sin(t/2)/(t/2))^2 / 2, free of cancellation.
template <typename S> inline S one_minus_cos_over_t2(S t) {
  const S h = sinc(t / S(2));
  return h * h / S(2);
}
// C = (t - sin t) / t^3
template <typename S> inline S t_minus_sin_over_t3(S t) {
  if (std::abs(t) < LieThresholds<S>::series) {
    static constexpr S c[] = {S(1) / S(6), S(-1) / S(120), S(1) / S(5040), S(-1) / S(362880),
                              S(1) / S(39916800), S(-1) / S(6227020800.0L)};
    return poly(c, t * t);
  }
  return (t - gimbal::sin<S>(t)) / (t * t * t);
}
// D = 1/t^2 - (1 + cos t) / (2 t sin t), the coefficient of hat^2 in J^{-1}.
template <typename S> inline S jinv_coefficient(S t) {
  if (std::abs(t) < LieThresholds<S>::series) {
    static constexpr S c[] = {S(1) / S(12), S(1) / S(720), S(1) / S(30240), S(1) / S(1209600),
                              S(1) / S(47900160), S(691) / S(1307674368000.0L)};
    return poly(c, t * t);
  }
  // (1 + cos t) / sin t = cot(t/2): finite at t = pi.
  S sh, ch;
  sincos<S>(t / S(2), sh, ch);
  return S(1) / (t * t) - ch / (S(2) * t * sh);
}
// (t^2 + 2 cos t - 2) / (2 t^4)
template <typename S> inline S se3_q_c3(S t) {
  if (std::abs(t) < LieThresholds<S>::series) {
    static constexpr S c[] = {S(1) / S(24), S(-1) / S(720), S(1) / S(40320), S(-1) / S(3628800),
                              S(1) / S(479001600), S(-1) / S(87178291200.0L)};
    return poly(c, t * t);
  }
  const S t2 = t * t;
  return (t2 + S(2) * gimbal::cos<S>(t) - S(2)) / (S(2) * t2 * t2);
}
// (2 t - 3 sin t + t cos t) / (2 t^5)
template <typename S> inline S se3_q_c4(S t) {
  if (std::abs(t) < LieThresholds<S>::series) {
    static constexpr S c[] = {S(1) / S(120), S(-1) / S(2520), S(1) / S(120960), S(-1) / S(9979200),
                              S(1) / S(1245404160.0L), S(-1) / S(217945728000.0L)};
    return poly(c, t * t);
  }
  const S t2 = t * t;
  return (S(2) * t - S(3) * gimbal::sin<S>(t) + t * gimbal::cos<S>(t)) / (S(2) * t2 * t2 * t);
}
}  // namespace detail

/// a x b, written out: Eigen's vectorised cross product of 3-vectors loads 4 lanes and
/// stalls on store forwarding; the scalar form is faster for both float and double.
template <typename S> inline Vec3<S> cross(const Vec3<S>& a, const Vec3<S>& b) {
  return Vec3<S>(a.y() * b.z() - a.z() * b.y(), a.z() * b.x() - a.x() * b.z(), a.x() * b.y() - a.y() * b.x());
}

/// R x and R^T x, written out for the per-tick recursions (same reason as cross).
template <typename S> inline Vec3<S> mul(const Mat3<S>& R, const Vec3<S>& x) {
  return Vec3<S>(R(0, 0) * x(0) + R(0, 1) * x(1) + R(0, 2) * x(2),
                 R(1, 0) * x(0) + R(1, 1) * x(1) + R(1, 2) * x(2),
                 R(2, 0) * x(0) + R(2, 1) * x(1) + R(2, 2) * x(2));
}
template <typename S> inline Vec3<S> mul_transpose(const Mat3<S>& R, const Vec3<S>& x) {
  return Vec3<S>(R(0, 0) * x(0) + R(1, 0) * x(1) + R(2, 0) * x(2),
                 R(0, 1) * x(0) + R(1, 1) * x(1) + R(2, 1) * x(2),
                 R(0, 2) * x(0) + R(1, 2) * x(1) + R(2, 2) * x(2));
}

/// A B for 3 x 3 matrices, written out: Eigen leaves the fixed-size product out of line on
/// the Cortex-M (and packs it for SSE2 on the host), which costs more than the 27 multiplies.
template <typename S> inline Mat3<S> mul(const Mat3<S>& A, const Mat3<S>& B) {
  Mat3<S> C;
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) C(i, j) = A(i, 0) * B(0, j) + A(i, 1) * B(1, j) + A(i, 2) * B(2, j);
  return C;
}
/// A^T B for 3 x 3 matrices, written out.
template <typename S> inline Mat3<S> mul_transpose(const Mat3<S>& A, const Mat3<S>& B) {
  Mat3<S> C;
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) C(i, j) = A(0, i) * B(0, j) + A(1, i) * B(1, j) + A(2, i) * B(2, j);
  return C;
}
/// A B^T for 3 x 3 matrices, written out.
template <typename S> inline Mat3<S> mul_by_transpose(const Mat3<S>& A, const Mat3<S>& B) {
  Mat3<S> C;
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) C(i, j) = A(i, 0) * B(j, 0) + A(i, 1) * B(j, 1) + A(i, 2) * B(j, 2);
  return C;
}

/// The adjugate of a 3 x 3 matrix, its rows the cross products of A's columns (a1 x a2,
/// a2 x a0, a0 x a1), and det A = a0 . (a1 x a2): A^-1 = adj / det.
template <typename S> inline S adjugate(const Mat3<S>& A, Mat3<S>& adj) {
  const Vec3<S> a0 = A.col(0), a1 = A.col(1), a2 = A.col(2);
  const Vec3<S> r0 = cross<S>(a1, a2);
  adj.row(0) = r0.transpose();
  adj.row(1) = cross<S>(a2, a0).transpose();
  adj.row(2) = cross<S>(a0, a1).transpose();
  return a0.dot(r0);
}

namespace so3 {

/// hat: R^3 -> so(3), hat(w) x = w x x.
template <typename S> inline Mat3<S> hat(const Vec3<S>& w) {
  Mat3<S> W;
  W << S(0), -w.z(), w.y(), w.z(), S(0), -w.x(), -w.y(), w.x(), S(0);
  return W;
}

/// vee: so(3) -> R^3 (reads the skew part; exact inverse of hat).
template <typename S> inline Vec3<S> vee(const Mat3<S>& W) {
  return Vec3<S>(W(2, 1) - W(1, 2), W(0, 2) - W(2, 0), W(1, 0) - W(0, 1)) / S(2);
}

/// Rodrigues: exp(hat(w)) = I + A hat(w) + B hat(w)^2, with hat(w)^2 = w w^T - t^2 I, written
/// out. A = sin t / t and B = (1 - cos t) / t^2 are even in t: below t^2 = 0.01 (every per-tick
/// increment of the loop) their Taylor series in t^2 reach round-off without sqrt or sin
/// (remainder below x^5 / 39916800 = 2.5e-18 for double).
template <typename S> inline Mat3<S> exp(const Vec3<S>& w) {
  const S x = w.x() * w.x() + w.y() * w.y() + w.z() * w.z();  // t^2
  S A, B;
  if (x < S(0.01)) {
    A = S(1) + x * (S(-1) / S(6) + x * (S(1) / S(120) + x * (S(-1) / S(5040) + x * (S(1) / S(362880)))));
    B = S(0.5) + x * (S(-1) / S(24) + x * (S(1) / S(720) + x * (S(-1) / S(40320) + x * (S(1) / S(3628800)))));
  } else {
    const S t = std::sqrt(x);
    A = detail::sinc(t);
    B = detail::one_minus_cos_over_t2(t);
  }
  const S Bxy = B * w.x() * w.y(), Bxz = B * w.x() * w.z(), Byz = B * w.y() * w.z();
  const S Ax = A * w.x(), Ay = A * w.y(), Az = A * w.z();
  const S d = S(1) - B * x;
  Mat3<S> R;
  R(0, 0) = d + B * w.x() * w.x(), R(0, 1) = Bxy - Az, R(0, 2) = Bxz + Ay;
  R(1, 0) = Bxy + Az, R(1, 1) = d + B * w.y() * w.y(), R(1, 2) = Byz - Ax;
  R(2, 0) = Bxz - Ay, R(2, 1) = Byz + Ax, R(2, 2) = d + B * w.z() * w.z();
  return R;
}

/// log: SO(3) -> R^3 with |result| in [0, pi]. Near the identity (trace > 2.99, below 8.1 deg,
/// as every per-tick error of the loop) from the skew part v = sin(t) u: log = (asin(s) / s) v
/// with s = |v|, the series in s^2 < 0.01 to round-off (remainder below 2e-17); elsewhere
/// through the quaternion (Shepperd's method in Eigen) and atan2, so it stays accurate at and
/// near pi, where the trace formula loses all precision.
template <typename S> inline Vec3<S> log(const Mat3<S>& R) {
  const S tr = R(0, 0) + R(1, 1) + R(2, 2);
  if (tr > S(2.99)) {
    const Vec3<S> v(S(0.5) * (R(2, 1) - R(1, 2)), S(0.5) * (R(0, 2) - R(2, 0)), S(0.5) * (R(1, 0) - R(0, 1)));
    const S x = v.x() * v.x() + v.y() * v.y() + v.z() * v.z();  // sin^2 t
    if (x < LieThresholds<S>::log_short) {
      // The same series to s^6: the rest is below 0.031 x^4, under an ulp here (a tracking
      // error of a tick is far below 0.01 rad).
      return (S(1) + x * (S(1) / S(6) + x * (S(3) / S(40) + x * (S(5) / S(112))))) * v;
    }
    if (x < S(0.01)) {
      // asin(s)/s = sum_k (2k)! / (4^k (k!)^2 (2k + 1)) s^(2k)
      const S k = S(1) + x * (S(1) / S(6) + x * (S(3) / S(40) + x * (S(5) / S(112) + x * (S(35) / S(1152) +
                  x * (S(63) / S(2816) + x * (S(231) / S(13312) + x * (S(143) / S(10240))))))));
      return k * v;
    }
  }
  Eigen::Quaternion<S> q(R);
  S w = q.w();
  Vec3<S> v = q.vec();
  if (w < S(0)) {  // choose the hemisphere that gives the angle in [0, pi]
    w = -w;
    v = -v;
  }
  const S n = v.norm();
  if (n < LieThresholds<S>::tiny) {
    // theta = 2 atan(n / w) ~ 2 n / w (1 - n^2 / (3 w^2))
    return (S(2) / w) * (S(1) - n * n / (S(3) * w * w)) * v;
  }
  const S theta = S(2) * std::atan2(n, w);
  return (theta / n) * v;
}

/// Left Jacobian J_l(w) = sum_k hat(w)^k / (k+1)!:  exp(w + d) ~ exp(J_l(w) d) exp(w).
template <typename S> inline Mat3<S> left_jacobian(const Vec3<S>& w) {
  const S t = w.norm();
  const Mat3<S> W = hat(w);
  return Mat3<S>::Identity() + detail::one_minus_cos_over_t2(t) * W +
         detail::t_minus_sin_over_t3(t) * W * W;
}
/// Inverse of the left Jacobian, finite for |w| < 2 pi.
template <typename S> inline Mat3<S> left_jacobian_inverse(const Vec3<S>& w) {
  const S t = w.norm();
  const Mat3<S> W = hat(w);
  return Mat3<S>::Identity() - W / S(2) + detail::jinv_coefficient(t) * W * W;
}
/// Right Jacobian J_r(w) = J_l(-w):  exp(w + d) ~ exp(w) exp(J_r(w) d).
template <typename S> inline Mat3<S> right_jacobian(const Vec3<S>& w) {
  return left_jacobian<S>(-w);
}
template <typename S> inline Mat3<S> right_jacobian_inverse(const Vec3<S>& w) {
  return left_jacobian_inverse<S>(-w);
}

/// Rotation from a unit quaternion given as [w, x, y, z] (MAVLink order).
template <typename S> inline Mat3<S> from_quaternion_wxyz(const Vec4<S>& q) {
  return Eigen::Quaternion<S>(q(0), q(1), q(2), q(3)).normalized().toRotationMatrix();
}
/// Unit quaternion [w, x, y, z] with w >= 0.
template <typename S> inline Vec4<S> to_quaternion_wxyz(const Mat3<S>& R) {
  Eigen::Quaternion<S> q(R);
  q.normalize();
  const S sgn = q.w() < S(0) ? S(-1) : S(1);
  return Vec4<S>(sgn * q.w(), sgn * q.x(), sgn * q.y(), sgn * q.z());
}

}  // namespace so3

/// Rigid transform g = (R, p): x_a = R x_b + p for g = g_{a,b}.
template <typename S> struct SE3 {
  Mat3<S> R = Mat3<S>::Identity();
  Vec3<S> p = Vec3<S>::Zero();

  static SE3 Identity() { return SE3(); }
  SE3 operator*(const SE3& o) const { return SE3{mul<S>(R, o.R), Vec3<S>(mul<S>(R, o.p) + p)}; }
  SE3 inverse() const {
    SE3 g;
    g.R = R.transpose();
    g.p = -(g.R * p);
    return g;
  }
  Vec3<S> act(const Vec3<S>& x) const { return R * x + p; }
  template <typename T> SE3<T> cast() const {
    return SE3<T>{R.template cast<T>(), p.template cast<T>()};
  }
};

namespace se3 {

/// hat: R^6 -> se(3), hat([w; v]) = [[hat(w), v], [0, 0]]  (eq 23).
template <typename S> inline Mat4<S> hat(const Vec6<S>& V) {
  Mat4<S> X = Mat4<S>::Zero();
  X.template topLeftCorner<3, 3>() = so3::hat<S>(V.template head<3>());
  X.template topRightCorner<3, 1>() = V.template tail<3>();
  return X;
}
template <typename S> inline Vec6<S> vee(const Mat4<S>& X) {
  Vec6<S> V;
  V << so3::vee<S>(X.template topLeftCorner<3, 3>()), X.template topRightCorner<3, 1>();
  return V;
}
template <typename S> inline Mat4<S> matrix(const SE3<S>& g) {
  Mat4<S> T = Mat4<S>::Identity();
  T.template topLeftCorner<3, 3>() = g.R;
  T.template topRightCorner<3, 1>() = g.p;
  return T;
}
template <typename S> inline SE3<S> from_matrix(const Mat4<S>& T) {
  return SE3<S>{T.template topLeftCorner<3, 3>(), T.template topRightCorner<3, 1>()};
}

/// exp: se(3) -> SE(3), R = exp(w), p = J_l(w) v.
template <typename S> inline SE3<S> exp(const Vec6<S>& V) {
  const Vec3<S> w = V.template head<3>();
  return SE3<S>{so3::exp<S>(w), so3::left_jacobian<S>(w) * V.template tail<3>()};
}
/// log: SE(3) -> se(3), w = log(R) (|w| <= pi), v = J_l^{-1}(w) p.
template <typename S> inline Vec6<S> log(const SE3<S>& g) {
  const Vec3<S> w = so3::log<S>(g.R);
  Vec6<S> V;
  V << w, so3::left_jacobian_inverse<S>(w) * g.p;
  return V;
}

/// exp(hat(A) theta) for a screw A = [xi; u] with |xi| = 1 (a revolute joint,
/// eq 18), one sine and one cosine: R = I + s hat(xi) + (1 - c) hat(xi)^2,
/// p = (I - R)(xi x u) + xi xi^T u theta.
template <typename S> inline SE3<S> exp_unit_screw(const Vec6<S>& A, S theta) {
  const Vec3<S> xi = A.template head<3>();
  const Vec3<S> u = A.template tail<3>();
  S s, c;
  sincos<S>(theta, s, c);
  // hat(xi)^2 = xi xi^T - I for a unit xi.
  SE3<S> g;
  g.R.noalias() = ((S(1) - c) * xi) * xi.transpose();
  g.R.diagonal().array() += c;
  g.R(0, 1) -= s * xi.z();
  g.R(1, 0) += s * xi.z();
  g.R(0, 2) += s * xi.y();
  g.R(2, 0) -= s * xi.y();
  g.R(1, 2) -= s * xi.x();
  g.R(2, 1) += s * xi.x();
  const Vec3<S> w = cross<S>(xi, u);
  g.p.noalias() = w - g.R * w + xi * (xi.dot(u) * theta);
  return g;
}

/// Adjoint Ad_g = [[R, 0], [hat(p) R, R]]  (eq 14).
template <typename S> inline Mat6<S> Ad(const SE3<S>& g) {
  Mat6<S> A;
  A.template topLeftCorner<3, 3>() = g.R;
  A.template topRightCorner<3, 3>().setZero();
  A.template bottomLeftCorner<3, 3>() = so3::hat<S>(g.p) * g.R;
  A.template bottomRightCorner<3, 3>() = g.R;
  return A;
}
/// Ad_g^{-1} = Ad_{g^{-1}}  (eq 17).
template <typename S> inline Mat6<S> Ad_inverse(const SE3<S>& g) { return Ad<S>(g.inverse()); }

/// ad_V = [[hat(w), 0], [hat(v), hat(w)]]  (eq 26).
template <typename S> inline Mat6<S> ad(const Vec6<S>& V) {
  Mat6<S> A;
  const Mat3<S> W = so3::hat<S>(V.template head<3>());
  A.template topLeftCorner<3, 3>() = W;
  A.template topRightCorner<3, 3>().setZero();
  A.template bottomLeftCorner<3, 3>() = so3::hat<S>(V.template tail<3>());
  A.template bottomRightCorner<3, 3>() = W;
  return A;
}

// Matrix-free actions used on the per-tick path.

/// Ad_g V (twist in frame b -> frame a for g = g_{a,b}).
template <typename S> inline Vec6<S> Ad_apply(const SE3<S>& g, const Vec6<S>& V) {
  Vec6<S> r;
  const Vec3<S> w = g.R * V.template head<3>();
  r << w, cross<S>(g.p, w) + g.R * V.template tail<3>();
  return r;
}
/// Ad_g^{-1} V (twist in frame a -> frame b for g = g_{a,b})  (eq 17, 20).
template <typename S> inline Vec6<S> Ad_inverse_apply(const SE3<S>& g, const Vec6<S>& V) {
  Vec6<S> r;
  const Vec3<S> w = V.template head<3>();
  r << g.R.transpose() * w, g.R.transpose() * (V.template tail<3>() - cross<S>(g.p, w));
  return r;
}
/// Ad_g^{-T} F (wrench in frame b -> frame a for g = g_{a,b}): [R m + p x R f; R f].
/// This is the carry of corrected eq (37), (41), (59).
template <typename S> inline Vec6<S> Ad_inverse_transpose_apply(const SE3<S>& g, const Vec6<S>& F) {
  Vec6<S> r;
  const Vec3<S> f = g.R * F.template tail<3>();
  r << g.R * F.template head<3>() + cross<S>(g.p, f), f;
  return r;
}
/// Ad_g^T F (wrench in frame a -> frame b for g = g_{a,b}): [R^T (m - p x f); R^T f].
template <typename S> inline Vec6<S> Ad_transpose_apply(const SE3<S>& g, const Vec6<S>& F) {
  Vec6<S> r;
  const Vec3<S> f = F.template tail<3>();
  r << g.R.transpose() * (F.template head<3>() - cross<S>(g.p, f)), g.R.transpose() * f;
  return r;
}
/// ad_V W = [w x w2; v x w2 + w x v2]  (eq 25-26).
template <typename S> inline Vec6<S> ad_apply(const Vec6<S>& V, const Vec6<S>& W) {
  Vec6<S> r;
  const Vec3<S> w = V.template head<3>(), v = V.template tail<3>();
  const Vec3<S> w2 = W.template head<3>(), v2 = W.template tail<3>();
  r << cross<S>(w, w2), cross<S>(v, w2) + cross<S>(w, v2);
  return r;
}
/// ad_V^T F = [m x w + f x v; f x w].
template <typename S> inline Vec6<S> ad_transpose_apply(const Vec6<S>& V, const Vec6<S>& F) {
  Vec6<S> r;
  const Vec3<S> w = V.template head<3>(), v = V.template tail<3>();
  const Vec3<S> m = F.template head<3>(), f = F.template tail<3>();
  r << cross<S>(m, w) + cross<S>(f, v), cross<S>(f, w);
  return r;
}

/// Left Jacobian of SE(3) in [w; v] order: [[J_l(w), 0], [Q(w, v), J_l(w)]]
/// (Barfoot's Q with rho = v, phi = w):  exp(V + d) ~ exp(J_l(V) d) exp(V).
template <typename S> inline Mat3<S> q_block(const Vec3<S>& w, const Vec3<S>& v) {
  const S t = w.norm();
  const Mat3<S> W = so3::hat<S>(w), P = so3::hat<S>(v);
  const Mat3<S> WP = W * P, PW = P * W, WPW = W * PW;
  return P / S(2) + detail::t_minus_sin_over_t3(t) * (WP + PW + WPW) +
         detail::se3_q_c3(t) * (W * WP + PW * W - S(3) * WPW) +
         detail::se3_q_c4(t) * (WPW * W + W * WPW);
}
template <typename S> inline Mat6<S> left_jacobian(const Vec6<S>& V) {
  const Vec3<S> w = V.template head<3>();
  const Mat3<S> J = so3::left_jacobian<S>(w);
  Mat6<S> A;
  A.template topLeftCorner<3, 3>() = J;
  A.template topRightCorner<3, 3>().setZero();
  A.template bottomLeftCorner<3, 3>() = q_block<S>(w, V.template tail<3>());
  A.template bottomRightCorner<3, 3>() = J;
  return A;
}
template <typename S> inline Mat6<S> left_jacobian_inverse(const Vec6<S>& V) {
  const Vec3<S> w = V.template head<3>();
  const Mat3<S> Ji = so3::left_jacobian_inverse<S>(w);
  Mat6<S> A;
  A.template topLeftCorner<3, 3>() = Ji;
  A.template topRightCorner<3, 3>().setZero();
  A.template bottomLeftCorner<3, 3>() = -Ji * q_block<S>(w, V.template tail<3>()) * Ji;
  A.template bottomRightCorner<3, 3>() = Ji;
  return A;
}
template <typename S> inline Mat6<S> right_jacobian(const Vec6<S>& V) {
  return left_jacobian<S>(-V);
}
template <typename S> inline Mat6<S> right_jacobian_inverse(const Vec6<S>& V) {
  return left_jacobian_inverse<S>(-V);
}

}  // namespace se3
}  // namespace gimbal
