// The corrections of docs/DESIGN.md "Corrections to the seed", one test each: the corrected
// form holds (against the library where it implements it) and the seed's printed form fails.
//
// The chain references here are written in the seed's own frames (COM frames {i}) with 6x6
// and 6N x 6N matrices in double, from the model's primary parameters only.
#include "chain_reference.hpp"
#include "core/dynamics.hpp"
#include "../support/reference_numerics.hpp"
#include "random_model.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <array>

namespace {

using namespace gimbal;
using gimbal::test::Case;
using gimbal::test::kPi;
using gimbal::test::near;
using gimbal::test::Rng;
using gimbal::test::State;

// Tolerances (relative to max(|reference|, 1) unless stated).
template <typename S> struct Tol;
template <> struct Tol<double> {
  static constexpr double holds = 1e-12;   // a corrected form against the library / an identity
  static constexpr double fd = 1e-8;       // against central differences in double (h = 1e-5)
  static constexpr double singular = 1e-12;  // smallest singular value at gimbal lock
};
template <> struct Tol<float> {
  static constexpr double holds = 2e-5;
  static constexpr double fd = 2e-6;
  static constexpr double singular = 1e-6;
};
// A printed form "fails" when it misses the corrected value by more than this (relative).
constexpr double kFails = 1e-2;

constexpr int kModels = 4, kStates = 4;
constexpr double kStep = 1e-5;

enum class Carry { corrected, printed };

/// Reference RNEA in the COM frames {i} (eq 20, 28, 37 with the chosen carry, 39 standard form).
template <int N> struct Pass {
  std::array<SE3<double>, std::size_t(N)> joint;  // g_{i-1,i}(q)
  std::array<Vec6<double>, std::size_t(N)> V, A, F;
  VecN<double, N> tau;
};
Mat6<double> carry_matrix(const SE3<double>& g, Carry c) {
  const Mat6<double> Ad = se3::Ad<double>(g);
  return c == Carry::corrected ? Mat6<double>(test::inverse(Ad).transpose()) : Mat6<double>(Ad.transpose());
}
template <int N> Pass<N> reference_pass(const Model<double, N>& m, const State<double, N>& s, Carry carry) {
  Pass<N> r;
  Vec6<double> V = s.base.twist, A = s.base.twist_dot;
  A.tail<3>() -= s.base.pose.R.transpose() * m.gravity;
  for (int i = 0; i < N; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const Vec6<double> Ai = m.screw.col(i);
    r.joint[k] = se3::from_matrix<double>(
        Mat4<double>(se3::matrix<double>(m.home[k]) * test::expm<4>(se3::hat<double>(Vec6<double>(Ai * s.q(i))))));
    const Mat6<double> Adi = test::inverse(se3::Ad<double>(r.joint[k]));
    V = Adi * V + Ai * s.qd(i);
    A = Adi * A + se3::ad<double>(V) * Ai * s.qd(i) + Ai * s.qdd(i);
    r.V[k] = V;
    r.A[k] = A;
  }
  Vec6<double> F = carry_matrix(m.tool, carry) * Vec6<double>(-s.tip);
  for (int i = N - 1; i >= 0; --i) {
    const auto k = static_cast<std::size_t>(i);
    const Mat6<double> G = link_inertia<double, N>(m, i);
    F = G * r.A[k] - se3::ad<double>(r.V[k]).transpose() * G * r.V[k] + F;
    r.F[k] = F;
    r.tau(i) = m.screw.col(i).dot(F);
    F = carry_matrix(r.joint[k], carry) * F;
  }
  return r;
}

template <typename C> class SeedCorrections : public ::testing::Test {};
#ifdef GIMBAL_TEST_PRODUCT_SIZES
// The aarch64 leg (GIMBAL_TEST_PRODUCT_SIZES) runs the product's size in both scalars: what it
// checks is the other architecture (FMA contraction, NEON packets, alignment), not every N,
// which this host's release build runs (each (scalar, N) pair costs CPU time to compile).
using Cases = ::testing::Types<Case<float, 3>, Case<double, 3>>;
#else
// Both scalars at the product's size, the smallest chain with a joint-to-joint carry (N = 2:
// correction 2 needs S != 0) and the largest (N = 7) once each.
using Cases = ::testing::Types<Case<double, 2>, Case<float, 3>, Case<double, 3>, Case<float, 7>>;
#endif
TYPED_TEST_SUITE(SeedCorrections, Cases, gimbal::test::CaseNames);

template <typename T> class SeedCorrectionsLie : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(SeedCorrectionsLie, Scalars, gimbal::test::ScalarNames);

// Correction 1, eq 37/41/59: the child wrench is carried by Ad^{-T}, which keeps the power
// through each joint, F_{i+1} . V_{i+1} = (Ad^{-T} F_{i+1}) . V_i with V_{i+1} = Ad^{-1} V_i, and
// reproduces rnea; the printed Ad^T breaks both.
TYPED_TEST(SeedCorrections, C1_ChildWrenchCarriedByAdInverseTranspose) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  Rng rng(600 + N);
  for (int im = 0; im < kModels; ++im) {
    const Model<S, N> ms = test::random_model<N>(rng).template cast<S>();
    const Model<double, N> md = ms.template cast<double>();
    for (int is = 0; is < kStates; ++is) {
      test::StateOptions so;
      so.tip = true;
      const State<S, N> ss = test::random_state<N>(rng, so).template cast<S>();
      const State<double, N> sd = ss.template cast<double>();
      const Pass<N> good = reference_pass<N>(md, sd, Carry::corrected);
      const Pass<N> bad = reference_pass<N>(md, sd, Carry::printed);
      Data<S, N> data;
      const VecN<S, N> tau = rnea<S, N>(ms, data, ss.base, ss.q, ss.qd, ss.qdd, ss.tip);
      EXPECT_TRUE(near(tau, good.tau, Tol<S>::holds));
      const double miss = test::max_abs_diff(bad.tau, good.tau) / std::max(1.0, test::max_abs(good.tau));
      EXPECT_GT(miss, kFails) << "the printed carry should not reproduce rnea";
      // power through joint i+1 (0-based i -> i+1): the child's wrench F on the child's twist
      // part V_{i+1} - A qd (the parent's motion seen in {i+1}) against the carried wrench on V_i
      double worst_good = 0, worst_bad = 0, scale = 1;
      for (int i = 0; i + 1 < N; ++i) {
        const auto k = static_cast<std::size_t>(i);
        const SE3<double>& g = good.joint[k + 1];
        const Vec6<double>& Fc = good.F[k + 1];
        const double child = Fc.dot(Vec6<double>(test::inverse(se3::Ad<double>(g)) * good.V[k]));
        const double parent_good = Vec6<double>(carry_matrix(g, Carry::corrected) * Fc).dot(good.V[k]);
        const double parent_bad = Vec6<double>(carry_matrix(g, Carry::printed) * Fc).dot(good.V[k]);
        scale = std::max(scale, std::abs(child));
        worst_good = std::max(worst_good, std::abs(parent_good - child));
        worst_bad = std::max(worst_bad, std::abs(parent_bad - child));
      }
      EXPECT_LT(worst_good, Tol<double>::holds * scale);
      EXPECT_GT(worst_bad, kFails * scale) << "the printed carry should break the power balance";
    }
  }
}

// Correction 2, section 2.2, eq 47, 66, 73a: S(theta) is nilpotent, S^N = 0 (S^T != 0);
// (I - S)^{-1} = I + S + ... + S^{N-1} = L(theta) with blocks Ad_{g_{j,i}}^{-1}; V = L (A qd + V_base)
// (eq 67) are rnea's twists; M = (L A)^T G (L A) is mass_matrix.
TYPED_TEST(SeedCorrections, C2_SIsNilpotentAndLIsItsResolvent) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  static_assert(N >= 2, "S = 0 for a single joint");
  using Eigen::MatrixXd;
  Rng rng(610 + N);
  for (int im = 0; im < kModels; ++im) {
    // The 6N x 6N algebra runs on the double model (its rotations orthonormal to 1e-16; the
    // float-rounded ones are not, and Ad_{g^{-1}} = Ad_g^{-1} needs them to be); the library
    // runs on the model cast to S.
    const Model<double, N> md = test::random_model<N>(rng);
    const Model<S, N> ms = md.template cast<S>();
    for (int is = 0; is < kStates; ++is) {
      const State<double, N> sd = test::random_state<N>(rng);
      const State<S, N> ss = sd.template cast<S>();
      const test::Frames<N> g0 = test::com_frames<N>(md, sd.q);  // g_{0,i}
      const int n6 = 6 * N;
      MatrixXd Sm = MatrixXd::Zero(n6, n6), L = MatrixXd::Zero(n6, n6), A = MatrixXd::Zero(n6, N),
               G = MatrixXd::Zero(n6, n6);
      for (int i = 0; i < N; ++i) {
        const auto k = static_cast<std::size_t>(i);
        if (i > 0) Sm.block<6, 6>(6 * i, 6 * (i - 1)) = test::inverse(se3::Ad<double>(g0[k - 1].inverse() * g0[k]));
        for (int j = 0; j <= i; ++j)
          L.block<6, 6>(6 * i, 6 * j) = test::inverse(se3::Ad<double>(g0[std::size_t(j)].inverse() * g0[k]));
        A.block<6, 1>(6 * i, i) = md.screw.col(i);
        G.block<6, 6>(6 * i, 6 * i) = link_inertia<double, N>(md, i);
      }
      MatrixXd P = MatrixXd::Identity(n6, n6), sum = MatrixXd::Zero(n6, n6);
      for (int k = 0; k < N; ++k) {
        sum += P;
        P = P * Sm;
      }
      EXPECT_TRUE(P.isZero(0.0)) << "S^N must vanish exactly";
      EXPECT_GT(test::max_abs(MatrixXd(Sm.transpose())), 0.1) << "S^T = 0 as printed";
      const MatrixXd resolvent = test::inverse(MatrixXd(MatrixXd::Identity(n6, n6) - Sm));
      EXPECT_TRUE(near(resolvent, sum, Tol<double>::holds));
      EXPECT_TRUE(near(resolvent, L, Tol<double>::holds));
      // eq 67 against the library's twists (joint frames {J_i} -> COM frames by Ad_{T_i})
      Eigen::VectorXd Vbase = Eigen::VectorXd::Zero(n6);
      Vbase.head<6>() = test::inverse(se3::Ad<double>(g0[0])) * sd.base.twist;
      const Eigen::VectorXd V = L * (A * sd.qd + Vbase);
      Data<S, N> data;
      rnea<S, N>(ms, data, ss.base, ss.q, ss.qd, ss.qdd);
      for (int i = 0; i < N; ++i) {
        const auto k = static_cast<std::size_t>(i);
        const Vec6<S> Vi = se3::Ad_apply<S>(ms.joint_frame[k], data.twist[k]);
        EXPECT_TRUE(near(Vi, Vec6<double>(V.segment<6>(6 * i)), Tol<S>::holds)) << "link " << i;
      }
      const MatrixXd LA = L * A;
      const MatrixXd M = LA.transpose() * G * LA;
      EXPECT_TRUE(near(mass_matrix<S, N>(ms, data, ss.q), M, Tol<S>::holds, 0.0));
    }
  }
}

// Correction 3, eq 74-75: Gamma(theta, theta-dot, tau, F) is the forward dynamics, tau -> qdd:
// forward_dynamics equals eq 75 assembled from M, c + g, J and friction (seed signs:
// tau_f^xi = -friction, Phi F_tip = -J^T F_tip), rnea is its inverse, and it is not rnea.
TYPED_TEST(SeedCorrections, C3_Eq74IsTheForwardDynamics) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  Rng rng(620 + N);
  for (int im = 0; im < kModels; ++im) {
    test::ModelOptions opt;
    opt.friction = true;
    const Model<S, N> ms = test::random_model<N>(rng, opt).template cast<S>();
    for (int is = 0; is < kStates; ++is) {
      test::StateOptions so;
      so.tip = true;
      const State<S, N> ss = test::random_state<N>(rng, so).template cast<S>();
      Data<S, N> data;
      const VecN<double, N> b = bias_torque<S, N>(ms, data, ss.base, ss.q, ss.qd).template cast<double>();
      const MatN<double, N> M = mass_matrix<S, N>(ms, data, ss.q).template cast<double>();
      forward_kinematics<S, N>(ms, data, ss.q);
      const Mat6N<double, N> J = body_jacobian<S, N>(ms, data).template cast<double>();
      const VecN<double, N> tau_f = -friction_torque<S, N>(ms, ss.qd).template cast<double>();
      const VecN<double, N> Phi_F = -(J.transpose() * ss.tip.template cast<double>());
      const VecN<double, N> eq75 =
          M.partialPivLu().solve(VecN<double, N>(ss.tau.template cast<double>() + tau_f - b - Phi_F));
      const VecN<S, N> qdd = forward_dynamics<S, N>(ms, data, ss.base, ss.q, ss.qd, ss.tau, ss.tip);
      const double bias = test::max_abs(b);  // tau - (c + g) cancels terms of this size
      EXPECT_TRUE(near(M * qdd.template cast<double>(), VecN<double, N>(M * eq75), Tol<S>::holds, 1.0 + bias));
      EXPECT_TRUE(near(rnea<S, N>(ms, data, ss.base, ss.q, ss.qd, qdd, ss.tip), ss.tau, Tol<S>::holds, 1.0 + bias));
      // "inverse dynamics" is the other map: treating tau as an acceleration gives something else
      const VecN<S, N> not_qdd = rnea<S, N>(ms, data, ss.base, ss.q, ss.qd, ss.tau, ss.tip);
      EXPECT_GT(test::max_abs_diff(not_qdd, qdd), kFails * std::max(1.0, test::max_abs(qdd)));
    }
  }
}

// Correction 4, eq 39/64: tau_i = xi^T (M_{i-1,i} - hat(r) N_{i-1,i}) equals A_{b_i}^T F_{i-1,i} when r
// is the joint's position relative to the COM (u = r x xi; any point of the axis), and fails
// with the opposite sign of r. In matrix form (K1 A)^T (K1 - hat(r) K2) = A^T (eq 64, 73a-d).
TYPED_TEST(SeedCorrections, C4_Eq39WithJointPositionRelativeToCom) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  Rng rng(630 + N);
  for (int im = 0; im < kModels; ++im) {
    // m0: exact revolute screws (|xi| = 1, u = r x xi) for the algebra; ms: what the S code
    // runs; md: ms back in double for the reference pass.
    const Model<double, N> m0 = test::random_model<N>(rng);
    const Model<S, N> ms = m0.template cast<S>();
    const Model<double, N> md = ms.template cast<double>();
    for (int is = 0; is < kStates; ++is) {
      test::StateOptions so;
      so.tip = true;
      const State<S, N> ss = test::random_state<N>(rng, so).template cast<S>();
      const State<double, N> sd = ss.template cast<double>();
      Data<S, N> data;
      const VecN<S, N> tau = rnea<S, N>(ms, data, ss.base, ss.q, ss.qd, ss.qdd, ss.tip);
      const Pass<N> ref = reference_pass<N>(md, sd, Carry::corrected);
      double worst_flip = 0;
      for (int i = 0; i < N; ++i) {
        const auto k = static_cast<std::size_t>(i);
        // the library's F_{i-1,i} (in {J_i}) seen in {i}: F_i = Ad_{T_i}^{-T} F_J
        const Vec6<S> Fs = se3::Ad_inverse_transpose_apply<S>(ms.joint_frame[k], data.wrench[k]);
        EXPECT_TRUE(near(Fs, ref.F[k], Tol<S>::holds)) << "joint " << i;
        const Vec6<double> F = Fs.template cast<double>();
        const Vec3<double> Mo = F.head<3>(), Nf = F.tail<3>();
        const Vec3<double> xi = m0.screw.col(i).template head<3>(), u = m0.screw.col(i).template tail<3>();
        const Vec3<double> r = xi.cross(u);  // the point of the axis nearest the COM: u = r x xi
        EXPECT_TRUE(near(r.cross(xi), u, Tol<double>::holds));
        const double tau39 = xi.dot(Mo - r.cross(Nf));
        const double tau39_shifted = xi.dot(Mo - Vec3<double>(r + 0.7 * xi).cross(Nf));
        const double tau39_flipped = xi.dot(Mo + r.cross(Nf));
        EXPECT_TRUE(near(tau39, double(tau(i)), Tol<S>::holds, 1.0 + test::max_abs(F)));
        EXPECT_TRUE(near(tau39_shifted, double(tau(i)), Tol<S>::holds, 1.0 + test::max_abs(F)));
        EXPECT_TRUE(near(tau39, m0.screw.col(i).dot(F), Tol<double>::holds, 1.0 + test::max_abs(F)));
        worst_flip = std::max(worst_flip, std::abs(tau39_flipped - tau39) / (1.0 + std::abs(tau39)));
      }
      EXPECT_GT(worst_flip, kFails) << "r of the opposite sign should break eq 39";
      // (K1 A)^T (K1 - hat(r) K2) = A^T, blockwise: xi^T [I, -hat(r)] = [xi^T, u^T]
      for (int i = 0; i < N; ++i) {
        const Vec3<double> xi = m0.screw.col(i).template head<3>(), u = m0.screw.col(i).template tail<3>();
        Eigen::Matrix<double, 3, 6> K;
        K << Mat3<double>::Identity(), -so3::hat<double>(xi.cross(u));
        EXPECT_TRUE(near(Vec6<double>(K.transpose() * xi), Vec6<double>(m0.screw.col(i)), Tol<double>::holds));
      }
    }
  }
}

// Correction 5, eq 84-88 and 95-99: J^{-T}(e) e = e (left and right Jacobians), hence
// e^T J^{-1}(e) K e = e^T K e for any positive-definite K, while J^{-1}(e) K e != K e (the
// printed steps through e_R^{-1} would need it). The error dynamics de/dt = J_l^{-1}(e) omega_e
// (spatial, R_e-dot R_e^T = hat(omega_e)) and J_r^{-1}(e) omega_e (tool, R_e^T R_e-dot) by central
// differences; with omega_e = -K e, dV/dt = e . de/dt = -e^T K e.
TYPED_TEST(SeedCorrectionsLie, C5_LyapunovRateWithJacobianInverse) {
  using S = TypeParam;
  Rng rng(640);
  int differ = 0, cases = 0;
  for (int n = 0; n < 200; ++n) {
    const double angle = n == 0 ? kPi - 1e-3 : (n == 1 ? 1e-5 : rng.uniform(0.0, kPi - 1e-3));
    const Vec3<S> e = rng.rotation_vector(angle, angle).template cast<S>();
    const Mat3<S> K = rng.spd3(0.5, 3.0).template cast<S>();
    const Mat3<S> Jli = so3::left_jacobian_inverse<S>(e), Jri = so3::right_jacobian_inverse<S>(e);
    EXPECT_TRUE(near(Vec3<S>(Jli.transpose() * e), e, Tol<S>::holds));
    EXPECT_TRUE(near(Vec3<S>(Jri.transpose() * e), e, Tol<S>::holds));
    const double eKe = double(e.dot(K * e));
    EXPECT_TRUE(near(double(e.dot(Jli * K * e)), eKe, Tol<S>::holds));
    EXPECT_TRUE(near(double(e.dot(Jri * K * e)), eKe, Tol<S>::holds));
    if (angle > 0.5) {
      ++cases;
      const Vec3<S> Ke = K * e;
      if (test::max_abs_diff(Vec3<S>(Jli * Ke), Ke) > kFails * test::max_abs(Ke)) ++differ;
    }
    // error dynamics by central differences (double), omega_e = -K e
    const Vec3<double> ed = e.template cast<double>(), w = -(K.template cast<double>() * ed);
    const Mat3<double> Re = so3::exp<double>(ed);
    const Vec3<double> de_spatial = (so3::log<double>(so3::exp<double>(Vec3<double>(kStep * w)) * Re) -
                                     so3::log<double>(so3::exp<double>(Vec3<double>(-kStep * w)) * Re)) / (2 * kStep);
    const Vec3<double> de_tool = (so3::log<double>(Re * so3::exp<double>(Vec3<double>(kStep * w))) -
                                  so3::log<double>(Re * so3::exp<double>(Vec3<double>(-kStep * w)))) / (2 * kStep);
    const Vec3<S> ws = w.template cast<S>();
    EXPECT_TRUE(near(Vec3<S>(Jli * ws), de_spatial, Tol<S>::fd));
    EXPECT_TRUE(near(Vec3<S>(Jri * ws), de_tool, Tol<S>::fd));
    EXPECT_TRUE(near(ed.dot(de_spatial), -eKe, Tol<S>::fd));
    EXPECT_TRUE(near(ed.dot(de_tool), -eKe, Tol<S>::fd));
  }
  EXPECT_GT(differ, cases * 9 / 10) << "J^{-1}(e) K e = K e only when K e is parallel to e";
  // an explicit instance: e along x+y/2, K = diag(1, 5, 10)
  const Vec3<S> e(S(1), S(0.5), S(0));
  const Mat3<S> K = Vec3<S>(S(1), S(5), S(10)).asDiagonal();
  EXPECT_GT(test::max_abs_diff(Vec3<S>(so3::left_jacobian_inverse<S>(e) * K * e), Vec3<S>(K * e)), 0.5);
}

// Correction 5, antipodal case: at |e| = pi the log is ambiguous (log R and -log R both map to
// R); so3::log returns angle pi, and just past pi it jumps to the antipode.
TYPED_TEST(SeedCorrectionsLie, C5_AntipodalAtPi) {
  using S = TypeParam;
  Rng rng(641);
  for (int n = 0; n < 20; ++n) {
    const Vec3<double> a = rng.unit3();
    const Mat3<S> R = so3::exp<double>(Vec3<double>(kPi * a)).template cast<S>();
    const Vec3<S> e = so3::log<S>(R);
    EXPECT_TRUE(near(double(e.norm()), kPi, Tol<S>::holds));
    EXPECT_TRUE(near(so3::exp<S>(e), R, Tol<S>::holds));
    EXPECT_TRUE(near(so3::exp<S>(Vec3<S>(-e)), R, Tol<S>::holds));
    // past the cut locus: log(exp((pi + d) a)) = -(pi - d) a
    const double d = 1e-2;
    const Vec3<S> past = so3::log<S>(so3::exp<S>(Vec3<double>((kPi + d) * a).template cast<S>()));
    EXPECT_TRUE(near(past, Vec3<double>(-(kPi - d) * a), 10 * Tol<S>::holds));
  }
}

/// Yaw-roll-pitch gimbal (joint axes z, x, y), link frames aligned with the base at q = 0.
template <typename S> Model<S, 3> yaw_roll_pitch() {
  Model<double, 3> m;
  const Vec3<double> axes[] = {Vec3<double>::UnitZ(), Vec3<double>::UnitX(), Vec3<double>::UnitY()};
  const Vec3<double> offsets[] = {Vec3<double>(0, 0, -0.05), Vec3<double>(0.04, 0, -0.03), Vec3<double>(0, 0.03, 0)};
  for (int i = 0; i < 3; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const Vec3<double> r(0.01 * i, -0.02, 0.015);  // joint position relative to the COM
    m.screw.col(i) << axes[k], r.cross(axes[k]);
    m.home[k] = SE3<double>{Mat3<double>::Identity(), offsets[k]};
    m.mass(i) = 0.3;
    m.inertia.col(i) << 1e-3, 2e-3, 2.5e-3;
  }
  m.tool = SE3<double>{Mat3<double>::Identity(), Vec3<double>(0.02, 0, 0)};
  m.base_inertia = spatial_inertia<double>(1.0, Vec3<double>::Zero(), Mat3<double>::Identity() * 1e-2);
  m.finalize();
  return m.template cast<S>();
}

// Correction 6, eq 102-103, 107: J_omega of a yaw-roll-pitch gimbal is singular in gimbal lock
// (roll = +-pi/2 aligns the pitch axis with the yaw axis): its smallest singular value is ~0,
// while away from the lock it is about |cos(roll)|.
TYPED_TEST(SeedCorrectionsLie, C6_AngularJacobianSingularInGimbalLock) {
  using S = TypeParam;
  const Model<S, 3> m = yaw_roll_pitch<S>();
  Data<S, 3> data;
  auto sigma_min = [&](double yaw, double roll, double pitch) {
    forward_kinematics<S, 3>(m, data, Vec3<S>(S(yaw), S(roll), S(pitch)));
    body_jacobian<S, 3>(m, data);
    const Mat3<double> Jw = angular_jacobian<S, 3>(data).template cast<double>();
    return test::singular_values(Jw).minCoeff();
  };
  Rng rng(650);
  for (int n = 0; n < 20; ++n) {
    const double yaw = rng.uniform(-kPi, kPi), pitch = rng.uniform(-kPi, kPi);
    for (double roll : {kPi / 2, -kPi / 2}) {
      // float: the roll angle itself is off pi/2 by up to ~4e-8 rad
      EXPECT_LT(sigma_min(yaw, roll, pitch), Tol<S>::singular) << "yaw " << yaw << " pitch " << pitch;
      forward_kinematics<S, 3>(m, data, Vec3<S>(S(yaw), S(roll), S(pitch)));
      body_jacobian<S, 3>(m, data);
      const Mat3N<S, 3> Jw = angular_jacobian<S, 3>(data);
      EXPECT_TRUE(near(Vec3<S>(Jw.col(0).cross(Jw.col(2))), Vec3<S>::Zero(), Tol<S>::singular * 10))
          << "yaw and pitch axes aligned";
    }
    const double roll = rng.uniform(-1.2, 1.2);
    EXPECT_GT(sigma_min(yaw, roll, pitch), 0.5 * std::cos(roll));
  }
}

// Correction 7, eq 9-11: an eigen-solver may return P with det P = -1, so R_b = R_c P is not a
// rotation; flipping one column gives a proper rotation with P Lambda P^T = I_c.
TYPED_TEST(SeedCorrectionsLie, C7_EigenvectorsMayFormAReflection) {
  using S = TypeParam;
  Rng rng(660);
  int improper = 0;
  for (int n = 0; n < 200; ++n) {
    const Mat3<S> Ic = rng.spd3(1e-3, 5e-3).template cast<S>();
    const test::SymmetricEigen3<S> eig = test::symmetric_eigen(Ic);
    Mat3<S> P = eig.vectors;
    const Mat3<S> Lambda = eig.values.asDiagonal();
    EXPECT_TRUE(near(Mat3<S>(P * Lambda * P.transpose()), Ic, Tol<S>::holds, 1e-3));
    if (P.determinant() > S(0)) continue;
    ++improper;
    EXPECT_TRUE(near(double(P.determinant()), -1.0, Tol<S>::holds));
    // eq 11 with this P: R_b = R_c P is a reflection, which no quaternion represents
    const Mat3<S> Rc = rng.rotation().template cast<S>();
    const Mat3<S> Rb = Rc * P;
    EXPECT_TRUE(near(double(Rb.determinant()), -1.0, Tol<S>::holds));
    EXPECT_GT(test::max_abs_diff(so3::from_quaternion_wxyz<S>(so3::to_quaternion_wxyz<S>(Rb)), Rb), 0.1);
    // the fix: flip one column
    P.col(0) = -P.col(0);
    EXPECT_TRUE(near(double(P.determinant()), 1.0, Tol<S>::holds));
    EXPECT_TRUE(near(Mat3<S>(P.transpose() * P), Mat3<S>::Identity(), Tol<S>::holds));
    EXPECT_TRUE(near(Mat3<S>(P * Lambda * P.transpose()), Ic, Tol<S>::holds, 1e-3));
    EXPECT_TRUE(near(so3::from_quaternion_wxyz<S>(so3::to_quaternion_wxyz<S>(Mat3<S>(Rc * P))), Mat3<S>(Rc * P),
                     Tol<S>::holds));
  }
  EXPECT_GT(improper, 0) << "no eigenbasis with det -1 in 200 random inertias";
}

}  // namespace
