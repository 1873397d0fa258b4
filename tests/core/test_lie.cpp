// SO(3) and SE(3) of firmware/core/lie.hpp, for float and double: hat/vee, exp/log on the
// hard cases (identity, tiny angles, both sides of the series branches, exactly pi, pi - 1e-6, conjugated pi rotations,
// quaternion w = -1, 1000 random elements), adjoints and the matrix-free actions, left and
// right Jacobians against central finite differences, quaternion round trips.
//
// Float code is compared with references computed in double (finite differences in float
// are useless): the double reference is evaluated at the float input cast back to double.
#include "core/lie.hpp"
#include "../support/reference_numerics.hpp"
#include "random_model.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace {

using namespace gimbal;
using gimbal::test::kPi;
using gimbal::test::near;
using gimbal::test::Rng;

// Tolerances: absolute unless the name says relative; O(1) quantities (angles up to pi,
// translations up to 1 m).
template <typename S> struct Tol;
template <> struct Tol<double> {
  static constexpr double roundtrip = 2e-14;  // exp(log(R)) = R, log(exp(w)) = w (measured worst 1.3e-15)
  static constexpr double small_rel = 5e-15;  // log(exp(w)) = w relative to |w| <= 1e-5
  static constexpr double pi_angle = 1e-14;   // |log(R)| = pi at the cut locus
  static constexpr double algebra = 2e-14;    // Ad / ad identities and actions (measured 1.9e-15)
  static constexpr double expm = 5e-14;       // exp vs series matrix exponential (measured 4.9e-15)
  static constexpr double jacobian = 5e-10;   // vs central differences, h = 1e-5 in double (measured 3e-11)
  static constexpr double inverse = 1e-14;    // J^{-1} J = I (measured 1e-15)
};
template <> struct Tol<float> {  // float epsilon 1.2e-7; measured worst 6e-7
  static constexpr double roundtrip = 2e-6;
  static constexpr double small_rel = 1e-6;
  static constexpr double pi_angle = 1e-6;
  static constexpr double algebra = 2e-6;
  static constexpr double expm = 1e-6;
  static constexpr double jacobian = 1.5e-6;  // float function vs double central differences
  static constexpr double inverse = 1.5e-6;
};

template <typename S> Vec3<S> to(const Vec3<double>& v) { return v.template cast<S>(); }
template <typename S> Vec6<S> to(const Vec6<double>& v) { return v.template cast<S>(); }
template <typename S> Vec3<double> back(const Vec3<S>& v) { return v.template cast<double>(); }

Mat3<double> rot_x_pi() { return Vec3<double>(1, -1, -1).asDiagonal(); }
Mat3<double> rot_y_pi() { return Vec3<double>(-1, 1, -1).asDiagonal(); }
Mat3<double> rot_z_pi() { return Vec3<double>(-1, -1, 1).asDiagonal(); }

/// The hard rotation vectors below pi (log(exp(w)) = w must hold) for scalar S.
template <typename S> std::vector<Vec3<double>> hard_vectors_below_pi(Rng& rng) {
  std::vector<Vec3<double>> ws;
  const Vec3<double> axes[] = {Vec3<double>::UnitX(), Vec3<double>::UnitY(), Vec3<double>::UnitZ(),
                               rng.unit3(), rng.unit3()};
  for (const Vec3<double>& a : axes) {
    // 0.05 to 0.1002: both sides of so3::exp's series branch (t^2 < 0.01) and of log's
    // (trace > 2.99, t < 0.10017).
    for (double t : {1e-5, 1e-9, 1e-3, 0.05, 0.0999, 0.1, 0.1001, 0.1002, 0.3, 1.0, 2.0, kPi - 1e-3, kPi - 1e-6,
                     double(LieThresholds<S>::series), double(LieThresholds<S>::tiny)}) {
      ws.push_back(a * t);
      ws.push_back(-a * t);
    }
  }
  return ws;
}

template <typename T> class Lie : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(Lie, Scalars, gimbal::test::ScalarNames);

// eq 23: hat and vee are inverse; hat(w) x = w x x; hat(V) acts on homogeneous points.
TYPED_TEST(Lie, HatVeeAreInverse) {
  using S = TypeParam;
  Rng rng(101);
  for (int n = 0; n < 100; ++n) {
    const Vec3<S> w = to<S>(rng.vec3(-3, 3)), x = to<S>(rng.vec3(-3, 3));
    const Mat3<S> W = so3::hat<S>(w);
    EXPECT_EQ(so3::vee<S>(W), w);
    EXPECT_EQ(Mat3<S>(W + W.transpose()), Mat3<S>::Zero());
    EXPECT_TRUE(near(W * x, w.cross(x), Tol<S>::algebra));
    EXPECT_EQ(so3::hat<S>(so3::vee<S>(W)), W);
    Vec6<S> V;
    V << w, x;
    const Mat4<S> X = se3::hat<S>(V);
    EXPECT_EQ(se3::vee<S>(X), V);
    EXPECT_EQ(Vec4<S>(X.row(3).transpose()), Vec4<S>::Zero());
    const Vec3<S> y = to<S>(rng.vec3(-1, 1));
    const Vec4<S> yh(y.x(), y.y(), y.z(), S(1));
    EXPECT_TRUE(near(Vec4<S>(X * yh).template head<3>(), Vec3<S>(w.cross(y) + x), Tol<S>::algebra));
  }
}

// eq 3, 18, 23: Rodrigues (so3::exp), se3::exp and the unit-screw exponential of eq 18 against
// a series matrix exponential computed in double.
TYPED_TEST(Lie, ExpMatchesSeriesExponential) {
  using S = TypeParam;
  Rng rng(102);
  std::vector<Vec3<double>> ws = hard_vectors_below_pi<S>(rng);
  for (int n = 0; n < 200; ++n) ws.push_back(rng.rotation_vector(0, kPi));
  for (const Vec3<double>& w0 : ws) {
    const Vec3<S> w = to<S>(w0);
    const Vec3<double> wd = back<S>(w);
    const Mat3<S> R = so3::exp<S>(w);
    EXPECT_TRUE(near(R, test::expm<3>(so3::hat<double>(wd)), Tol<S>::expm)) << "w = " << wd.transpose();
    Vec6<double> V0;
    V0 << wd, rng.vec3(-1, 1);
    const Vec6<S> V = to<S>(V0);
    const Vec6<double> Vd = V.template cast<double>();
    EXPECT_TRUE(near(se3::matrix<S>(se3::exp<S>(V)), test::expm<4>(se3::hat<double>(Vd)), Tol<S>::expm))
        << "V = " << Vd.transpose();
    // exp(hat(A) theta) for a unit screw A = [xi; u] (eq 18)
    Vec6<double> A0;
    A0 << rng.unit3(), rng.vec3(-0.5, 0.5);
    const Vec6<S> A = to<S>(A0);
    const S theta = S(rng.uniform(-4, 4));
    const Vec6<double> Ad = A.template cast<double>();
    EXPECT_TRUE(near(se3::matrix<S>(se3::exp_unit_screw<S>(A, theta)),
                     test::expm<4>(se3::hat<double>(Vec6<double>(Ad * double(theta)))), 2 * Tol<S>::expm));
  }
}

// eq 78, 91 (log), identity: exp(0) = I and log(I) = 0 exactly; quaternion w = -1 is the identity too.
TYPED_TEST(Lie, ExpLogIdentity) {
  using S = TypeParam;
  EXPECT_EQ(so3::exp<S>(Vec3<S>::Zero()), Mat3<S>::Identity());
  EXPECT_EQ(so3::log<S>(Mat3<S>::Identity()), Vec3<S>::Zero());
  const SE3<S> g = se3::exp<S>(Vec6<S>::Zero());
  EXPECT_EQ(g.R, Mat3<S>::Identity());
  EXPECT_EQ(g.p, Vec3<S>::Zero());
  EXPECT_EQ(se3::log<S>(SE3<S>::Identity()), Vec6<S>::Zero());
  // quaternion [w x y z] = [-1 0 0 0] represents the identity
  const Mat3<S> R = so3::from_quaternion_wxyz<S>(Vec4<S>(S(-1), S(0), S(0), S(0)));
  EXPECT_EQ(R, Mat3<S>::Identity());
  EXPECT_EQ(so3::log<S>(R), Vec3<S>::Zero());
  EXPECT_EQ(so3::to_quaternion_wxyz<S>(R), Vec4<S>(S(1), S(0), S(0), S(0)));
}

// eq 78, 91: log(exp(w)) = w below pi: tiny angles (relative), pi - 1e-6, pi - 1e-3, thresholds.
TYPED_TEST(Lie, LogOfExpBelowPi) {
  using S = TypeParam;
  Rng rng(103);
  for (const Vec3<double>& w0 : hard_vectors_below_pi<S>(rng)) {
    const Vec3<S> w = to<S>(w0);
    const Vec3<double> wd = back<S>(w);
    const Mat3<S> R = so3::exp<S>(w);
    const Vec3<S> l = so3::log<S>(R);
    if (wd.norm() <= 1e-5)
      EXPECT_TRUE(near(l, w, Tol<S>::small_rel, 0.0)) << "relative, |w| = " << wd.norm();
    else
      EXPECT_TRUE(near(l, w, Tol<S>::roundtrip)) << "|w| = " << wd.norm();
    EXPECT_TRUE(near(so3::exp<S>(l), R, Tol<S>::roundtrip));
  }
}

// eq 78, 91 near the identity (a tick's tracking error): relative to the angle, within a few ulp
// of the long-double log of the same matrix, on both sides of the short series (LieThresholds::log_short) and of
// the long one (sin^2 < 0.01).
TYPED_TEST(Lie, LogNearTheIdentityIsRelativelyExact) {
  using S = TypeParam;
  using L = long double;
  Rng rng(106);
  const double edge = std::asin(std::sqrt(double(LieThresholds<S>::log_short)));
  std::vector<double> ts = {1e-7, 1e-5, 1e-3, 0.003, 0.03, 0.0999, 0.1, 0.1001, 0.1002};
  for (double f : {0.999, 0.9999, 1.0, 1.0001, 1.001}) ts.push_back(edge * f);
  const double tol = std::is_same_v<S, float> ? 4e-7 : 2e-15;  // relative (measured worst: below 2 ulp)
  for (int axis = 0; axis < 6; ++axis) {
    const Vec3<double> a = axis < 3 ? Vec3<double>(Vec3<double>::Unit(axis)) : rng.unit3();
    for (double t : ts) {
      const Mat3<S> R = so3::exp<S>(to<S>(Vec3<double>(a * t)));
      const Eigen::Matrix<L, 3, 3> Rl = R.template cast<L>();
      const Eigen::Matrix<L, 3, 1> v(L(0.5) * (Rl(2, 1) - Rl(1, 2)), L(0.5) * (Rl(0, 2) - Rl(2, 0)),
                                     L(0.5) * (Rl(1, 0) - Rl(0, 1)));
      const L sn = v.norm(), cs = L(0.5) * (Rl.trace() - L(1));
      const Eigen::Matrix<L, 3, 1> want = (std::atan2(sn, cs) / sn) * v;
      const Vec3<S> got = so3::log<S>(R);
      const L err = (got.template cast<L>() - want).norm() / want.norm();
      EXPECT_LT(double(err), tol) << "t = " << t << ", axis " << a.transpose();
    }
  }
}

// eq 78, 91, correction 5: at exactly pi (x, y, z, random axes, Q Rx(pi) Q^T) the log is on the
// cut locus: angle exactly pi, log = +-pi axis, exp(log R) = exp(-log R) = R.
TYPED_TEST(Lie, LogAtPi) {
  using S = TypeParam;
  Rng rng(104);
  struct Case {
    Mat3<double> R;
    Vec3<double> axis;
  };
  std::vector<Case> cases = {{rot_x_pi(), Vec3<double>::UnitX()},
                             {rot_y_pi(), Vec3<double>::UnitY()},
                             {rot_z_pi(), Vec3<double>::UnitZ()}};
  const std::vector<Vec3<double>> axes = {Vec3<double>::UnitX(), Vec3<double>::UnitY(), Vec3<double>::UnitZ(),
                                         rng.unit3(), rng.unit3(), rng.unit3()};
  for (const Vec3<double>& a : axes) cases.push_back({so3::exp<double>(Vec3<double>(a * kPi)), a});
  for (int n = 0; n < 50; ++n) {  // conjugated pi rotations Q Rx(pi) Q^T
    const Mat3<double> Q = rng.rotation();
    cases.push_back({Q * rot_x_pi() * Q.transpose(), Q.col(0)});
  }
  for (const Case& c : cases) {
    const Mat3<S> R = c.R.template cast<S>();
    const Vec3<S> l = so3::log<S>(R);
    const Vec3<double> ld = back<S>(l);
    EXPECT_TRUE(near(ld.norm(), kPi, Tol<S>::pi_angle));
    EXPECT_LT(ld.norm(), kPi + 4 * Tol<S>::pi_angle);  // never beyond the cut locus
    const double sign = ld.dot(c.axis) >= 0 ? 1.0 : -1.0;
    EXPECT_TRUE(near(ld, Vec3<double>(sign * kPi * c.axis), 4 * Tol<S>::roundtrip));
    EXPECT_TRUE(near(so3::exp<S>(l), R, Tol<S>::roundtrip));
    EXPECT_TRUE(near(so3::exp<S>(Vec3<S>(-l)), R, Tol<S>::roundtrip));  // antipode: same R
    // SE(3) at pi: exp(log(g)) = g
    const SE3<S> g{R, to<S>(rng.vec3(-1, 1))};
    const SE3<S> h = se3::exp<S>(se3::log<S>(g));
    EXPECT_TRUE(near(h.R, g.R, Tol<S>::roundtrip));
    EXPECT_TRUE(near(h.p, g.p, 4 * Tol<S>::roundtrip));
  }
}

// eq 78, 91 (SO(3)) and the SE(3) log: 1000 random elements each way.
TYPED_TEST(Lie, RandomRoundTrips) {
  using S = TypeParam;
  Rng rng(105);
  for (int n = 0; n < 1000; ++n) {
    // log(exp(w)) = w for |w| < pi
    const Vec3<S> w = to<S>(rng.rotation_vector(0, kPi * (1 - 1e-6)));
    EXPECT_TRUE(near(so3::log<S>(so3::exp<S>(w)), w, Tol<S>::roundtrip));
    // exp(log(R)) = R, |log R| <= pi
    const Mat3<S> R = rng.rotation().template cast<S>();
    const Vec3<S> l = so3::log<S>(R);
    EXPECT_LE(double(l.norm()), kPi + Tol<S>::pi_angle);
    EXPECT_TRUE(near(so3::exp<S>(l), R, Tol<S>::roundtrip));
    // SE(3)
    Vec6<S> V;
    V << w, to<S>(rng.vec3(-1, 1));
    EXPECT_TRUE(near(se3::log<S>(se3::exp<S>(V)), V, 4 * Tol<S>::roundtrip));
    const SE3<S> g{R, to<S>(rng.vec3(-1, 1))};
    const SE3<S> h = se3::exp<S>(se3::log<S>(g));
    EXPECT_TRUE(near(h.R, g.R, Tol<S>::roundtrip));
    EXPECT_TRUE(near(h.p, g.p, 4 * Tol<S>::roundtrip));
  }
}

// eq 23 (SE(3) exp/log): log(exp(V)) = V at the hard rotation parts with a random translation.
TYPED_TEST(Lie, Se3LogOfExpHardCases) {
  using S = TypeParam;
  Rng rng(106);
  for (const Vec3<double>& w0 : hard_vectors_below_pi<S>(rng)) {
    Vec6<double> V0;
    V0 << w0, rng.vec3(-1, 1);
    const Vec6<S> V = to<S>(V0);
    const Vec6<S> l = se3::log<S>(se3::exp<S>(V));
    // v = J_l^{-1}(w) p amplifies by up to |J_l^{-1}| ~ pi^2/4 near pi
    EXPECT_TRUE(near(l, V, 8 * Tol<S>::roundtrip)) << "|w| = " << w0.norm();
  }
}

// eq 1, 15: group operations (product, inverse, action) against 4x4 homogeneous matrices.
TYPED_TEST(Lie, Se3GroupOperations) {
  using S = TypeParam;
  Rng rng(107);
  for (int n = 0; n < 100; ++n) {
    const SE3<S> a = rng.transform(1).cast<S>(), b = rng.transform(1).cast<S>();
    const Mat4<double> A = se3::matrix<S>(a).template cast<double>(), B = se3::matrix<S>(b).template cast<double>();
    EXPECT_TRUE(near(se3::matrix<S>(a * b), Mat4<double>(A * B), Tol<S>::algebra));
    EXPECT_TRUE(near(se3::matrix<S>(a.inverse()), Mat4<double>(A.inverse()), Tol<S>::algebra));
    const Vec3<S> x = to<S>(rng.vec3(-1, 1));
    const Vec4<double> xh(double(x.x()), double(x.y()), double(x.z()), 1.0);
    EXPECT_TRUE(near(a.act(x), Vec4<double>(A * xh).template head<3>(), Tol<S>::algebra));
    const SE3<S> c = se3::from_matrix<S>(se3::matrix<S>(a));
    EXPECT_EQ(c.R, a.R);
    EXPECT_EQ(c.p, a.p);
  }
}

// eq 14-17, 25: Ad(a) Ad(b) = Ad(ab), Ad(g^{-1}) = Ad(g)^{-1}, g hat(V) g^{-1} = hat(Ad_g V),
// [hat(V), hat(W)] = hat(ad_V W) = -hat(ad_W V).
TYPED_TEST(Lie, AdjointIdentities) {
  using S = TypeParam;
  Rng rng(108);
  for (int n = 0; n < 200; ++n) {
    const SE3<S> a = rng.transform(1).cast<S>(), b = rng.transform(1).cast<S>();
    const Vec6<S> V = to<S>(rng.vec6(-2, 2)), W = to<S>(rng.vec6(-2, 2));
    EXPECT_TRUE(near(Mat6<S>(se3::Ad<S>(a) * se3::Ad<S>(b)), se3::Ad<S>(a * b), Tol<S>::algebra));
    const Mat6<double> Ad_a = se3::Ad<S>(a).template cast<double>();
    EXPECT_TRUE(near(se3::Ad<S>(a.inverse()), test::inverse(Ad_a), Tol<S>::algebra));
    EXPECT_TRUE(near(se3::Ad_inverse<S>(a), test::inverse(Ad_a), Tol<S>::algebra));
    EXPECT_TRUE(near(Mat6<S>(se3::Ad_inverse<S>(a) * se3::Ad<S>(a)), Mat6<S>::Identity(), Tol<S>::algebra));
    const Mat4<S> G = se3::matrix<S>(a), Gi = se3::matrix<S>(a.inverse());
    EXPECT_TRUE(near(Mat4<S>(G * se3::hat<S>(V) * Gi), se3::hat<S>(Vec6<S>(se3::Ad<S>(a) * V)), Tol<S>::algebra));
    const Mat4<S> bracket = se3::hat<S>(V) * se3::hat<S>(W) - se3::hat<S>(W) * se3::hat<S>(V);
    EXPECT_TRUE(near(bracket, se3::hat<S>(Vec6<S>(se3::ad<S>(V) * W)), Tol<S>::algebra));
    EXPECT_TRUE(near(Vec6<S>(se3::ad<S>(V) * W), Vec6<S>(-(se3::ad<S>(W) * V)), Tol<S>::algebra));
  }
}

// eq 14, 17, 26, 37 (corrected carry): the matrix-free actions of the per-tick path equal the 6x6
// matrices (the inverses taken numerically in double, independent of Ad_inverse).
TYPED_TEST(Lie, MatrixFreeActionsEqualMatrices) {
  using S = TypeParam;
  Rng rng(109);
  for (int n = 0; n < 200; ++n) {
    const SE3<S> g = rng.transform(1).cast<S>();
    const Vec6<S> V = to<S>(rng.vec6(-2, 2)), F = to<S>(rng.vec6(-2, 2));
    const Vec6<double> Vd = V.template cast<double>(), Fd = F.template cast<double>();
    const Mat6<double> A = se3::Ad<S>(g).template cast<double>();
    const Mat6<double> Ai = test::inverse(A);
    EXPECT_TRUE(near(se3::Ad_apply<S>(g, V), Vec6<double>(A * Vd), Tol<S>::algebra));
    EXPECT_TRUE(near(se3::Ad_inverse_apply<S>(g, V), Vec6<double>(Ai * Vd), Tol<S>::algebra));
    EXPECT_TRUE(near(se3::Ad_inverse_transpose_apply<S>(g, F), Vec6<double>(Ai.transpose() * Fd), Tol<S>::algebra));
    EXPECT_TRUE(near(se3::Ad_transpose_apply<S>(g, F), Vec6<double>(A.transpose() * Fd), Tol<S>::algebra));
    const Mat6<double> adV = se3::ad<S>(V).template cast<double>();
    EXPECT_TRUE(near(se3::ad_apply<S>(V, F), Vec6<double>(adV * Fd), Tol<S>::algebra));
    EXPECT_TRUE(near(se3::ad_transpose_apply<S>(V, F), Vec6<double>(adV.transpose() * Fd), Tol<S>::algebra));
    // the pairing: (Ad^{-T} F) . V = F . (Ad^{-1} V)
    EXPECT_TRUE(near(double(se3::Ad_inverse_transpose_apply<S>(g, F).dot(V)),
                     double(F.dot(se3::Ad_inverse_apply<S>(g, V))), Tol<S>::algebra, 10.0));
  }
}

// Points where the Jacobians are tested: random, near zero (1e-5), near pi (pi - 1e-3), and
// either side of the series / closed-form switch of the scalar.
template <typename S> std::vector<Vec3<double>> jacobian_points(Rng& rng) {
  std::vector<Vec3<double>> ws;
  for (int n = 0; n < 40; ++n) ws.push_back(rng.rotation_vector(0, kPi));
  for (double t : {1e-5, kPi - 1e-3, 0.999 * double(LieThresholds<S>::series),
                   1.001 * double(LieThresholds<S>::series), 0.9 * double(LieThresholds<S>::tiny),
                   1.1 * double(LieThresholds<S>::tiny), 0.0}) {
    ws.push_back(rng.unit3() * t);
    ws.push_back(Vec3<double>::UnitZ() * t);
  }
  return ws;
}

constexpr double kStep = 1e-5;  // central-difference step [rad], in double

// exp(w + d) = exp(J_l(w) d) exp(w) and exp(w + d) = exp(w) exp(J_r(w) d), central differences.
Mat3<double> so3_left_fd(const Vec3<double>& w) {
  Mat3<double> J;
  const Mat3<double> Rt = so3::exp<double>(w).transpose();
  for (int k = 0; k < 3; ++k) {
    const Vec3<double> d = kStep * Vec3<double>::Unit(k);
    J.col(k) = (so3::log<double>(so3::exp<double>(Vec3<double>(w + d)) * Rt) -
                so3::log<double>(so3::exp<double>(Vec3<double>(w - d)) * Rt)) / (2 * kStep);
  }
  return J;
}
Mat3<double> so3_right_fd(const Vec3<double>& w) {
  Mat3<double> J;
  const Mat3<double> Rt = so3::exp<double>(w).transpose();
  for (int k = 0; k < 3; ++k) {
    const Vec3<double> d = kStep * Vec3<double>::Unit(k);
    J.col(k) = (so3::log<double>(Rt * so3::exp<double>(Vec3<double>(w + d))) -
                so3::log<double>(Rt * so3::exp<double>(Vec3<double>(w - d)))) / (2 * kStep);
  }
  return J;
}
Mat6<double> se3_left_fd(const Vec6<double>& V) {
  Mat6<double> J;
  const SE3<double> gi = se3::exp<double>(V).inverse();
  for (int k = 0; k < 6; ++k) {
    const Vec6<double> d = kStep * Vec6<double>::Unit(k);
    J.col(k) = (se3::log<double>(se3::exp<double>(Vec6<double>(V + d)) * gi) -
                se3::log<double>(se3::exp<double>(Vec6<double>(V - d)) * gi)) / (2 * kStep);
  }
  return J;
}
Mat6<double> se3_right_fd(const Vec6<double>& V) {
  Mat6<double> J;
  const SE3<double> gi = se3::exp<double>(V).inverse();
  for (int k = 0; k < 6; ++k) {
    const Vec6<double> d = kStep * Vec6<double>::Unit(k);
    J.col(k) = (se3::log<double>(gi * se3::exp<double>(Vec6<double>(V + d))) -
                se3::log<double>(gi * se3::exp<double>(Vec6<double>(V - d)))) / (2 * kStep);
  }
  return J;
}

// eq 82-84, 95: SO(3) left/right Jacobians against central differences, near 0, near pi, random.
TYPED_TEST(Lie, So3JacobiansMatchFiniteDifferences) {
  using S = TypeParam;
  Rng rng(110);
  for (const Vec3<double>& w0 : jacobian_points<S>(rng)) {
    const Vec3<S> w = to<S>(w0);
    const Vec3<double> wd = back<S>(w);
    EXPECT_TRUE(near(so3::left_jacobian<S>(w), so3_left_fd(wd), Tol<S>::jacobian)) << "|w| = " << wd.norm();
    EXPECT_TRUE(near(so3::right_jacobian<S>(w), so3_right_fd(wd), Tol<S>::jacobian)) << "|w| = " << wd.norm();
    // J_r(w) = J_l(-w) = J_l(w)^T, J_l(w) = exp(w) J_r(w)
    EXPECT_TRUE(near(so3::right_jacobian<S>(w), Mat3<S>(so3::left_jacobian<S>(w).transpose()), Tol<S>::algebra));
    EXPECT_TRUE(near(so3::left_jacobian<S>(w), Mat3<S>(so3::exp<S>(w) * so3::right_jacobian<S>(w)), Tol<S>::algebra));
  }
}

// SE(3) left/right Jacobians ([w; v] order, eq 23) against central differences.
TYPED_TEST(Lie, Se3JacobiansMatchFiniteDifferences) {
  using S = TypeParam;
  Rng rng(111);
  for (const Vec3<double>& w0 : jacobian_points<S>(rng)) {
    Vec6<double> V0;
    V0 << w0, rng.vec3(-1, 1);
    const Vec6<S> V = to<S>(V0);
    const Vec6<double> Vd = V.template cast<double>();
    EXPECT_TRUE(near(se3::left_jacobian<S>(V), se3_left_fd(Vd), 4 * Tol<S>::jacobian)) << "V = " << Vd.transpose();
    EXPECT_TRUE(near(se3::right_jacobian<S>(V), se3_right_fd(Vd), 4 * Tol<S>::jacobian)) << "V = " << Vd.transpose();
  }
}

// eq 85, 96: inverses times Jacobians = I (SO(3) and SE(3), left and right), and the inverses
// against a numerical inverse in double.
TYPED_TEST(Lie, JacobianInverses) {
  using S = TypeParam;
  Rng rng(112);
  for (const Vec3<double>& w0 : jacobian_points<S>(rng)) {
    const Vec3<S> w = to<S>(w0);
    EXPECT_TRUE(near(Mat3<S>(so3::left_jacobian_inverse<S>(w) * so3::left_jacobian<S>(w)), Mat3<S>::Identity(),
                     Tol<S>::inverse));
    EXPECT_TRUE(near(Mat3<S>(so3::right_jacobian_inverse<S>(w) * so3::right_jacobian<S>(w)), Mat3<S>::Identity(),
                     Tol<S>::inverse));
    const Mat3<double> Jl = so3::left_jacobian<double>(back<S>(w));
    EXPECT_TRUE(near(so3::left_jacobian_inverse<S>(w), Mat3<double>(Jl.inverse()), Tol<S>::inverse));
    Vec6<double> V0;
    V0 << w0, rng.vec3(-1, 1);
    const Vec6<S> V = to<S>(V0);
    EXPECT_TRUE(near(Mat6<S>(se3::left_jacobian_inverse<S>(V) * se3::left_jacobian<S>(V)), Mat6<S>::Identity(),
                     4 * Tol<S>::inverse));
    EXPECT_TRUE(near(Mat6<S>(se3::right_jacobian_inverse<S>(V) * se3::right_jacobian<S>(V)), Mat6<S>::Identity(),
                     4 * Tol<S>::inverse));
  }
}

// eq 84, 95, correction 5: J_l^{-T}(e) e = e (and the right one): the Jacobians fix their argument.
TYPED_TEST(Lie, JacobiansFixTheirArgument) {
  using S = TypeParam;
  Rng rng(113);
  for (const Vec3<double>& w0 : jacobian_points<S>(rng)) {
    const Vec3<S> e = to<S>(w0);
    EXPECT_TRUE(near(Vec3<S>(so3::left_jacobian_inverse<S>(e).transpose() * e), e, Tol<S>::algebra));
    EXPECT_TRUE(near(Vec3<S>(so3::right_jacobian_inverse<S>(e).transpose() * e), e, Tol<S>::algebra));
    EXPECT_TRUE(near(Vec3<S>(so3::left_jacobian_inverse<S>(e) * e), e, Tol<S>::algebra));
    EXPECT_TRUE(near(Vec3<S>(so3::left_jacobian<S>(e) * e), e, Tol<S>::algebra));
  }
}

// Conventions (quaternions at interfaces, eq 100 R_t): [w x y z] (MAVLink order), known values,
// w >= 0, round trips.
TYPED_TEST(Lie, QuaternionWxyz) {
  using S = TypeParam;
  const double h = std::sqrt(0.5);
  // 90 degrees about z: [cos 45, 0, 0, sin 45]; a wrong (xyzw) order would put it on x.
  const Mat3<S> Rz = so3::exp<S>(Vec3<S>(S(0), S(0), S(kPi / 2)));
  EXPECT_TRUE(near(so3::to_quaternion_wxyz<S>(Rz), Vec4<double>(h, 0, 0, h), Tol<S>::algebra));
  EXPECT_TRUE(near(so3::from_quaternion_wxyz<S>(Vec4<S>(S(h), S(0), S(0), S(h))), Rz, Tol<S>::algebra));
  // 180 degrees about x from q = [0 1 0 0]
  EXPECT_TRUE(near(so3::from_quaternion_wxyz<S>(Vec4<S>(S(0), S(1), S(0), S(0))), rot_x_pi(), Tol<S>::algebra));
  Rng rng(114);
  for (int n = 0; n < 1000; ++n) {
    const Mat3<S> R = rng.rotation().template cast<S>();
    const Vec4<S> q = so3::to_quaternion_wxyz<S>(R);
    EXPECT_GE(q(0), S(0));
    EXPECT_TRUE(near(double(q.norm()), 1.0, Tol<S>::algebra));
    EXPECT_TRUE(near(so3::from_quaternion_wxyz<S>(q), R, Tol<S>::roundtrip));
    EXPECT_TRUE(near(so3::from_quaternion_wxyz<S>(Vec4<S>(-q)), R, Tol<S>::roundtrip));  // q and -q
    EXPECT_TRUE(near(so3::from_quaternion_wxyz<S>(Vec4<S>(S(3) * q)), R, Tol<S>::roundtrip));  // normalised
    // q = [cos(t/2), sin(t/2) a] is exp(t a)
    const Vec3<double> a = rng.unit3();
    const double t = rng.uniform(-kPi, kPi);
    const Vec4<double> qa(std::cos(t / 2), std::sin(t / 2) * a.x(), std::sin(t / 2) * a.y(), std::sin(t / 2) * a.z());
    EXPECT_TRUE(near(so3::from_quaternion_wxyz<S>(qa.template cast<S>()), so3::exp<S>(to<S>(Vec3<double>(t * a))),
                     Tol<S>::roundtrip));
    EXPECT_TRUE(near(so3::to_quaternion_wxyz<S>(so3::from_quaternion_wxyz<S>(qa.template cast<S>())),
                     Vec4<double>(qa(0) < 0 ? -qa : qa), Tol<S>::roundtrip));
  }
}

}  // namespace
