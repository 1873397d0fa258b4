// The rate loop (eq 102-112): the computed torque makes the tool's angular acceleration equal
// the commanded one, checked against forward dynamics and finite differences of the tool
// rate (independent of the law's own kinematics); the singularity-robust inverse; anti-windup;
// the PID-only baseline.
#include "control/rate_law.hpp"
#include "../core/random_model.hpp"

#include <gtest/gtest.h>

namespace {

using namespace gimbal;
using namespace gimbal::control;
using gimbal::test::Case;
using gimbal::test::Rng;

// What the tick runs before the rate law: forward kinematics and the body Jacobian at q.
template <typename S, int N> void kinematics(const Model<S, N>& m, Data<S, N>& d, const VecN<S, N>& q) {
  forward_kinematics<S, N>(m, d, q);
  body_jacobian<S, N>(m, d);
}

template <typename T> class RateLawTest : public ::testing::Test {};
#ifdef GIMBAL_TEST_PRODUCT_SIZES
// The aarch64 leg: the product's size in both scalars (the host runs N = 6 too).
using Cases = ::testing::Types<Case<float, 3>, Case<double, 3>>;
#else
using Cases = ::testing::Types<Case<float, 3>, Case<double, 3>, Case<double, 6>>;
#endif
TYPED_TEST_SUITE(RateLawTest, Cases, gimbal::test::CaseNames);

// Tool body rate omega_t(q, qd, omega_0) = R_0t(q)^T omega_0 + (J^b qd)_omega (eq 102), by the
// product of joint exponentials in the seed's frames (home and screw), not the law's code.
template <int N>
Vec3<double> tool_rate(const Model<double, N>& m, const VecN<double, N>& q, const VecN<double, N>& qd,
                       const Vec3<double>& w0) {
  // Orientation R_0t and the tool rate by composing each joint's rotation: w_{i} = R^T (w_{i-1}) + xi qd.
  Mat3<double> R = Mat3<double>::Identity();
  Vec3<double> w = w0;  // in the current frame
  for (int i = 0; i < N; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const Vec3<double> xi = m.screw.col(i).template head<3>();
    const Mat3<double> Ri = m.home[k].R * so3::exp<double>(Vec3<double>(xi * q(i)));
    w = Ri.transpose() * w + xi * qd(i);
    R = R * Ri;
  }
  return m.tool.R.transpose() * w;
}

TYPED_TEST(RateLawTest, ComputedTorqueGivesTheCommandedToolAcceleration) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  Rng rng(71 + N);
  const double tol = std::is_same_v<S, float> ? 2e-3 : 1e-8;
  double worst = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const Model<double, N> md = test::through<S, N>(test::random_model<N>(rng));
    const Model<S, N> m = md.template cast<S>();
    test::State<double, N> st = test::through<S, N>(test::random_state<N>(rng));
    st.base.twist.template tail<3>().setZero();  // v = 0: the estimator's convention
    ControllerConfig<S, N> c;
    c.torque_limit.setConstant(S(1e6));
    c.jacobian_threshold = S(0);  // exact inverse (rank checked below)
    Data<S, N> data;
    RateController<S, N> law;
    law.configure(c, m, data);
    const Vec3<S> wc = rng.vec3(-1, 1).cast<S>(), wcd = rng.vec3(-5, 5).cast<S>(), wt = rng.vec3(-1, 1).cast<S>();
    const BaseMotion<S> base{st.base.pose.template cast<S>(), st.base.twist.template cast<S>(),
                             st.base.twist_dot.template cast<S>()};
    kinematics<S, N>(m, data, st.q.template cast<S>());
    const RateOutput<S, N>& out = law.compute(m, data, base, st.qd.template cast<S>(), wc, wcd, wt);
    if (out.manipulability < S(0.2)) continue;  // too close to singular for an exact check
    // The plant's answer to that torque: forward dynamics in double.
    Data<double, N> dd;
    const VecN<double, N> qdd =
        forward_dynamics<double, N>(md, dd, st.base, st.q, st.qd, out.unlimited.template cast<double>());
    // omega_t-dot by central differences along q + qd h + qdd h^2/2, qd + qdd h, w0 + w0dot h.
    const double h = 1e-4;  // fourth-order stencil: truncation ~h^4, round-off ~1e-16 / h
    const Vec3<double> w0 = st.base.twist.template head<3>(), w0d = st.base.twist_dot.template head<3>();
    auto rate_at = [&](double t) {
      const VecN<double, N> q = st.q + st.qd * t + qdd * (t * t / 2), qd = st.qd + qdd * t;
      return tool_rate<N>(md, q, qd, w0 + w0d * t);
    };
    const Vec3<double> achieved =
        (8.0 * (rate_at(h) - rate_at(-h)) - (rate_at(2 * h) - rate_at(-2 * h))) / (12 * h);
    const ControllerConfig<S, N>& cc = c;
    const Gains<S> g = gains_from_bandwidth<S>(cc.tuning);
    const Vec3<double> e = (wc - wt).template cast<double>();
    const Vec3<double> nu = double(g.kp) * e + double(g.ki) * e * (1.0 / double(c.rate_hz)) + wcd.template cast<double>();
    if constexpr (N >= 3) {
      const double err = (achieved - nu).norm() / std::max(1.0, nu.norm());
      worst = std::max(worst, err);
      EXPECT_LT(err, tol) << "trial " << trial << " achieved " << achieved.transpose() << " wanted " << nu.transpose();
    }
  }
  this->RecordProperty("worst_relative_error", std::to_string(worst));
}

// Computed torque feeds the model's joint friction forward at the reference joint rates
// qd_ref = J^-1 (w_c - R_0t^T w_0), viscous qd_ref + coulomb tanh(qd_ref / friction_velocity),
// checked against the same law on the frictionless model; never at the measured rates, so the
// sign of a resting joint's measured rate does not flip the torque (the core's rnea(), used as
// the positive control, flips it by 2 coulomb).
TYPED_TEST(RateLawTest, FrictionIsFedForwardAtTheReferenceRatesWithoutChatter) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  Rng rng(29 + N);
  test::ModelOptions opt;
  opt.friction = true;
  const double tol = std::is_same_v<S, float> ? 2e-4 : 1e-10;
  for (int trial = 0; trial < 20; ++trial) {
    const Model<double, N> md = test::through<S, N>(test::random_model<N>(rng, opt));
    Model<double, N> md0 = md;
    md0.viscous.setZero();
    md0.coulomb.setZero();
    const Model<S, N> m = md.template cast<S>(), m0 = md0.template cast<S>();
    test::State<double, N> st = test::through<S, N>(test::random_state<N>(rng));
    st.base.twist.template tail<3>().setZero();
    ControllerConfig<S, N> c;
    c.torque_limit.setConstant(S(1e6));
    c.jacobian_threshold = S(0);
    Data<S, N> data, data0;
    RateController<S, N> law, law0;
    law.configure(c, m, data);
    law0.configure(c, m0, data0);
    const Vec3<S> wc = rng.vec3(-0.2, 0.2).cast<S>(), wt = rng.vec3(-0.2, 0.2).cast<S>();
    const BaseMotion<S> base{st.base.pose.template cast<S>(), st.base.twist.template cast<S>(),
                             st.base.twist_dot.template cast<S>()};
    const VecN<S, N> q = st.q.template cast<S>(), qd = st.qd.template cast<S>();
    kinematics<S, N>(m, data, q);
    kinematics<S, N>(m0, data0, q);
    const RateOutput<S, N>& out = law.compute(m, data, base, qd, wc, Vec3<S>::Zero(), wt);
    if (out.manipulability < S(0.2)) continue;
    const VecN<double, N> t = out.unlimited.template cast<double>();
    const VecN<double, N> t0 = law0.compute(m0, data0, base, qd, wc, Vec3<S>::Zero(), wt).unlimited.template cast<double>();
    // The reference rates, independently: double kinematics, the exact (N = 3) or minimum-norm
    // (N > 3) inverse.
    Data<double, N> dd;
    forward_kinematics<double, N>(md, dd, st.q);
    body_jacobian<double, N>(md, dd);
    const Mat3N<double, N> J = dd.body_jacobian.template topRows<3>();
    const Vec3<double> w0_tool = dd.tool.R.transpose() * st.base.twist.template head<3>();
    const Vec3<double> w_rel = wc.template cast<double>() - w0_tool;
    VecN<double, N> qd_ref;
    if constexpr (N <= 3)
      qd_ref = (J.transpose() * J).inverse() * J.transpose() * w_rel;
    else
      qd_ref = J.transpose() * (J * J.transpose()).inverse() * w_rel;
    for (int i = 0; i < N; ++i) {
      const double f = md.viscous(i) * qd_ref(i) + md.coulomb(i) * std::tanh(qd_ref(i) / double(c.friction_velocity));
      EXPECT_NEAR(t(i) - t0(i), f, tol * std::max(1.0, std::abs(t(i)))) << "trial " << trial << " joint " << i;
    }
  }
  // A resting joint: the measured rate's sign does not matter.
  const Model<S, N> m = test::random_model<N>(rng, opt).template cast<S>();
  ControllerConfig<S, N> c;
  c.torque_limit.setConstant(S(1e6));
  Data<S, N> data;
  RateController<S, N> law;
  law.configure(c, m, data);
  const VecN<S, N> q = VecN<S, N>::Zero();
  VecN<S, N> qd = VecN<S, N>::Constant(S(1e-6));
  const BaseMotion<S> base{};
  kinematics<S, N>(m, data, q);
  const VecN<S, N> up = law.compute(m, data, base, qd, Vec3<S>::Zero(), Vec3<S>::Zero(), Vec3<S>::Zero()).unlimited;
  law.reset();
  const VecN<S, N> down = law.compute(m, data, base, VecN<S, N>(-qd), Vec3<S>::Zero(), Vec3<S>::Zero(), Vec3<S>::Zero()).unlimited;
  EXPECT_LT((up - down).norm(), S(1e-4) * std::max(S(1), up.norm()));
  // Positive control: inverse dynamics at the measured rates flips by 2 coulomb.
  const VecN<S, N> r_up = rnea<S, N>(m, data, base, q, qd, VecN<S, N>::Zero());
  const VecN<S, N> r_down = rnea<S, N>(m, data, base, q, VecN<S, N>(-qd), VecN<S, N>::Zero());
  EXPECT_GT((r_up - r_down).norm(), S(1.9) * m.coulomb.norm());
}

TYPED_TEST(RateLawTest, DampedInverseIsExactAwayFromSingularitiesAndBoundedAtThem) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  Rng rng(5);
  const S lambda = S(0.05), w0 = S(0.15);
  for (int trial = 0; trial < 50; ++trial) {
    Mat3N<S, N> J = Mat3N<S, N>::Zero();
    for (int i = 0; i < N; ++i) J.col(i) = rng.unit3().cast<S>();
    Eigen::Matrix<S, N, 3> Ji;
    const S w = damped_inverse<S, N>(J, lambda, w0, Ji);
    // The manipulability is sqrt det of the Gram matrix (J^T J for N <= 3, else J J^T), in double.
    const Eigen::Matrix<double, 3, N> Jd = J.template cast<double>();
    const double gram = N <= 3 ? (Jd.transpose() * Jd).determinant() : (Jd * Jd.transpose()).determinant();
    const double w_tol = std::is_same_v<S, float> ? 1e-5 : 1e-12;
    EXPECT_NEAR(double(w), std::sqrt(std::max(gram, 0.0)), w_tol);
    if (w > w0) {
      // Full row rank and undamped: J J# = I (exact right inverse).
      EXPECT_LT((J * Ji - Mat3<S>::Identity()).cwiseAbs().maxCoeff(), S(std::is_same_v<S, float> ? 1e-4 : 1e-10));
    }
    // Make it singular: column 1 parallel to column 0 (N = 3: two axes aligned, gimbal lock).
    J.col(1) = J.col(0);
    if constexpr (N == 3) {
      const S ws = damped_inverse<S, N>(J, lambda, w0, Ji);
      EXPECT_LT(ws, S(1e-3));
      ASSERT_TRUE(Ji.allFinite());
      // ||(J^T J + l^2)^-1 J^T|| <= 1 / (2 l) for the singular values of J.
      Eigen::JacobiSVD<Eigen::Matrix<double, N, 3>> svd(Ji.template cast<double>());
      EXPECT_LE(svd.singularValues()(0), 1.0 / (2.0 * double(lambda)) * (1 + 1e-4));
    }
  }
}

// A blocked joint (at its limit, Controller::update_blocked) leaves the task: with its column
// zeroed (and, N <= 3, its bit set), J# has that row zero and is the free joints' own inverse,
// undamped while their manipulability (sqrt det of their Gram matrix) is above the threshold:
// the free columns F give F# = (F^T F)^-1 F^T (N <= 3) or F^T (F F^T)^-1 (N > 3), computed here
// in double by Eigen's LDLT. (Without the bit, the N = 3 inverse of the zeroed J would damp the
// free joints as at a singularity.)
TYPED_TEST(RateLawTest, DampedInverseOfTheFreeJointsWhenOneIsBlocked) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  Rng rng(17);
  const S lambda = S(0.1), w0 = S(0.15);
  const double tol = std::is_same_v<S, float> ? 1e-4 : 1e-10;
  int undamped = 0;
  for (int trial = 0; trial < 50; ++trial) {
    Mat3N<S, N> J = Mat3N<S, N>::Zero();
    for (int i = 0; i < N; ++i) J.col(i) = rng.unit3().cast<S>();
    const int b = trial % N;
    J.col(b).setZero();
    Eigen::Matrix<S, N, 3> Ji;
    const S w = damped_inverse<S, N>(J, lambda, w0, Ji, nullptr, nullptr, 1u << b);
    ASSERT_TRUE(Ji.allFinite());
    EXPECT_EQ(Ji.row(b).cwiseAbs().maxCoeff(), S(0));
    Eigen::Matrix<double, 3, N - 1> F;
    for (int i = 0, k = 0; i < N; ++i) {
      if (i != b) F.col(k++) = J.col(i).template cast<double>();
    }
    Eigen::Matrix<double, N - 1, 3> Fi;
    double gram = 0;
    if constexpr (N <= 3) {
      const Eigen::Matrix<double, N - 1, N - 1> G = F.transpose() * F;
      gram = G.determinant();
      Fi = G.ldlt().solve(F.transpose());
    } else {
      const Mat3<double> G = F * F.transpose();
      gram = G.determinant();
      Fi = G.ldlt().solve(F).transpose();
    }
    EXPECT_NEAR(double(w), std::sqrt(std::max(gram, 0.0)), tol);
    if (double(w) > double(w0) * (1 + 1e-3)) {
      ++undamped;
      for (int i = 0, k = 0; i < N; ++i) {
        if (i == b) continue;
        EXPECT_LT((Ji.row(i).template cast<double>() - Fi.row(k++)).cwiseAbs().maxCoeff(), tol) << trial;
      }
    }
  }
  EXPECT_GT(undamped, 25);  // most random pairs of axes are far from parallel
}

TYPED_TEST(RateLawTest, DampedInverseIsContinuousAtTheThreshold) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  if constexpr (N == 3) {
    // Columns e_x, e_y and (cos a, 0, sin a): w = |sin a|; sweep a through w = w0.
    const S w0 = S(0.15);
    Eigen::Matrix<S, N, 3> prev = Eigen::Matrix<S, N, 3>::Zero();
    bool first = true;
    for (double a = 0.10; a < 0.20; a += 1e-4) {
      Mat3N<S, N> J;
      J.col(0) = Vec3<S>::UnitX();
      J.col(1) = Vec3<S>::UnitY();
      J.col(2) = Vec3<S>(S(std::cos(a)), S(0), S(std::sin(a)));
      Eigen::Matrix<S, N, 3> Ji;
      damped_inverse<S, N>(J, S(0.05), w0, Ji);
      if (!first) {
        EXPECT_LT((Ji - prev).cwiseAbs().maxCoeff(), S(0.05)) << "jump at a = " << a;
      }
      prev = Ji;
      first = false;
    }
  }
}

// A yaw-pitch-roll gimbal looking straight down: the yaw (z) and the roll (-z) axes are one, and
// the pan about the vertical can go to either. The weighted damping gives it to the joints in
// the inverse ratio of their weights: a continuous yaw (0.1) takes ten elevenths, a roll at mid
// range (1) the rest; the weights grow without bound toward a limit (Chan and Dubey's gradient).
// Unweighted, the least-norm split turned the roll at half the pan rate into its stop.
TYPED_TEST(RateLawTest, NearASingularityTheLighterJointTakesTheTurn) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  if constexpr (N == 3) {
    Model<S, N> m;
    m.lower = VecN<S, N>(-std::numeric_limits<S>::infinity(), S(-0.8), S(-0.8));
    m.upper = VecN<S, N>(std::numeric_limits<S>::infinity(), S(2.1), S(0.8));
    const VecN<S, N> mid(S(0.3), S(0.65), S(0));
    const VecN<S, N> w = joint_limit_weights<S, N>(m, mid);
    EXPECT_EQ(w(0), S(0.1));
    EXPECT_NEAR(double(w(1)), 1.0, 1e-6);  // mid-range
    EXPECT_NEAR(double(w(2)), 1.0, 1e-6);
    // Toward the limit: 1 + r^2 |2q - u - l| / (4 (u - q)^2 (q - l)^2) at q = 0.6 of a +-0.8 range.
    const VecN<S, N> near(S(0), S(0.65), S(0.6));
    const S w_near = joint_limit_weights<S, N>(m, near)(2);
    EXPECT_NEAR(double(w_near), 1 + 2.56 * 1.2 / (4 * 0.04 * 1.96), 1e-4);
    const VecN<S, N> at_stop(S(0), S(0), S(0.79));
    const S w_stop = joint_limit_weights<S, N>(m, at_stop)(2);
    EXPECT_GT(w_stop, S(1000));
    Mat3N<S, N> J;
    J.col(0) = Vec3<S>::UnitZ();
    J.col(1) = Vec3<S>::UnitY();
    J.col(2) = -Vec3<S>::UnitZ();
    Eigen::Matrix<S, N, 3> Ji;
    damped_inverse<S, N>(J, S(0.05), S(0.15), Ji, &m, &mid);
    const VecN<S, N> qd = Ji * Vec3<S>::UnitZ();  // pan at 1 rad/s
    EXPECT_NEAR(double(qd(0) - qd(2)), 1.0, 0.01);    // the pan is made
    // in the weights' ratio (float: A is near singular, its inverse good to 1e-3)
    const double ratio_tol = std::is_same_v<S, float> ? 1e-2 : 1e-6;
    EXPECT_NEAR(double(qd(0) / -qd(2)), 10.0, ratio_tol);
    damped_inverse<S, N>(J, S(0.05), S(0.15), Ji);
    EXPECT_NEAR(double(Ji.row(0) * Vec3<S>::UnitZ()), 0.5, 1e-3);  // unweighted: half each
  }
}

TYPED_TEST(RateLawTest, IntegratorDoesNotWindUpInSaturation) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  Rng rng(9);
  const Model<S, N> m = test::random_model<N>(rng).template cast<S>();
  ControllerConfig<S, N> c;
  c.torque_limit.setConstant(S(0.01));
  Data<S, N> data;
  RateController<S, N> law;
  law.configure(c, m, data);
  const VecN<S, N> q = VecN<S, N>::Constant(S(0.3)), qd = VecN<S, N>::Zero();
  const BaseMotion<S> base{};
  // A large persistent error saturates the torque: the integrator must not grow.
  kinematics<S, N>(m, data, q);
  for (int k = 0; k < 2000; ++k)
    law.compute(m, data, base, qd, Vec3<S>(S(2), S(-1), S(1)), Vec3<S>::Zero(), Vec3<S>::Zero());
  EXPECT_TRUE(law.compute(m, data, base, qd, Vec3<S>(S(2), S(-1), S(1)), Vec3<S>::Zero(), Vec3<S>::Zero()).saturated);
  EXPECT_LT(law.integral().norm(), S(1e-6)) << "integral " << law.integral().transpose();
  // Positive control: without saturation it integrates (this random chain sits within the
  // damped inverse's threshold at q, where the integral takes only the reachable part J J# e:
  // the threshold off, all of it).
  c.torque_limit.setConstant(S(1e6));
  c.jacobian_threshold = S(0);
  law.configure(c, m, data);
  kinematics<S, N>(m, data, q);
  for (int k = 0; k < 10; ++k)
    law.compute(m, data, base, qd, Vec3<S>(S(0.2), S(-0.1), S(0.1)), Vec3<S>::Zero(), Vec3<S>::Zero());
  EXPECT_NEAR(double(law.integral().x()), 10 * 0.2 / 1000.0, 1e-6);
}

TYPED_TEST(RateLawTest, PidOnlyBaselineHasNoModelFeedForward) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  Rng rng(13);
  const Model<S, N> m = test::random_model<N>(rng).template cast<S>();
  ControllerConfig<S, N> c;
  c.rate_law = RateLaw::pid_only;
  c.torque_limit.setConstant(S(1e6));
  Data<S, N> data;
  RateController<S, N> law;
  law.configure(c, m, data);
  const VecN<S, N> q = rng.vec<N>(-1, 1).template cast<S>(), qd = rng.vec<N>(-1, 1).template cast<S>();
  BaseMotion<S> base{};
  base.twist_dot(5) = S(3);  // a base acceleration the computed torque would compensate
  kinematics<S, N>(m, data, q);
  // Zero error: no torque at all (the computed-torque law would output the gravity and bias torque).
  const VecN<S, N> t0 = law.compute(m, data, base, qd, Vec3<S>::Zero(), Vec3<S>::Zero(), Vec3<S>::Zero()).torque;
  EXPECT_EQ(t0.norm(), S(0));
  // With an error: tau = diag(M(0)) J# (Kp e + Ki e dt), computed here independently.
  law.reset();
  kinematics<S, N>(m, data, q);
  const Vec3<S> e(S(0.1), S(-0.2), S(0.05));
  const VecN<S, N> t = law.compute(m, data, base, qd, e, Vec3<S>::Zero(), Vec3<S>::Zero()).torque;
  Data<double, N> dd;
  const Model<double, N> md = m.template cast<double>();
  const VecN<double, N> Mdiag = mass_matrix<double, N>(md, dd, VecN<double, N>::Zero()).diagonal();
  forward_kinematics<double, N>(md, dd, q.template cast<double>());
  body_jacobian<double, N>(md, dd);
  const Mat3N<double, N> J = dd.body_jacobian.template topRows<3>();
  Eigen::Matrix<double, N, 3> Ji;
  damped_inverse<double, N>(J, double(c.jacobian_damping), double(c.jacobian_threshold), Ji);
  const Gains<double> g = gains_from_bandwidth<double>(Tuning<double>{double(c.tuning.rate_natural_frequency_hz),
                                                                   double(c.tuning.rate_damping),
                                                                   double(c.tuning.pose_bandwidth_hz)});
  const VecN<double, N> expect = Mdiag.cwiseProduct(Ji * (e.template cast<double>() * (g.kp + g.ki / 1000.0)));
  EXPECT_LT((t.template cast<double>() - expect).norm(), (std::is_same_v<S, float> ? 1e-4 : 1e-12) * (1 + expect.norm()));
}

}  // namespace
