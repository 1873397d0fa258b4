// Dynamics of firmware/core/dynamics.hpp on random chains, N = 1, 2, 3, 6, 7, float and double:
// M symmetric positive definite and equal to the kinetic energy's Hessian, rnea against bias
// and M (columns from rnea differences), forward dynamics round trips on a moving base with
// friction and tip wrench, power balance, the skew symmetry of Mdot - 2C with C from
// Christoffel symbols, the base wrench against the rate of change of the total momentum
// (and the weight at rest), the tip wrench as -J^T F, friction signs, gravity torque as the
// gradient of the potential energy.
//
// Identities between the library's own functions are checked in the scalar under test;
// references from finite differences are always taken in double, on the model the S-typed
// code sees (cast to S and back).
#include "chain_reference.hpp"
#include "core/dynamics.hpp"
#include "random_model.hpp"
#include "../support/reference_numerics.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

namespace {

using namespace gimbal;
using gimbal::test::Case;
using gimbal::test::near;
using gimbal::test::Rng;
using gimbal::test::State;

// Tolerances, relative to max(|reference|, 1) unless stated (torques up to ~30 N m).
template <typename S> struct Tol;
template <> struct Tol<double> {
  static constexpr double exact = 1e-12;  // identities between the library's functions
  static constexpr double solve = 1e-12;  // forward dynamics qdd round trip, relative to |qdd|
  static constexpr double fd = 1e-7;      // vs central differences in double (h = 1e-5)
};
template <> struct Tol<float> {
  static constexpr double exact = 2e-5;   // the same identities evaluated in float
  static constexpr double solve = 2e-6;   // forward dynamics, relative to its natural error scale
  static constexpr double fd = 2e-5;      // float functions vs double finite differences
};

constexpr double kStep = 1e-5;  // central-difference step [rad], [s]
constexpr int kModels = 6, kStates = 6;

/// Eigenvalues of a symmetric matrix (dynamic size: one instantiation for every N, compiled
/// once in tests/support/reference_numerics.cpp).
Eigen::VectorXd eigenvalues(const Eigen::MatrixXd& M) { return test::symmetric_eigenvalues(M); }

template <typename S> BaseMotion<S> resting(const SE3<S>& pose) {
  BaseMotion<S> b;
  b.pose = pose;
  return b;
}

template <typename C> class Dynamics : public ::testing::Test {};
#ifdef GIMBAL_TEST_PRODUCT_SIZES
// The aarch64 leg (GIMBAL_TEST_PRODUCT_SIZES) runs the product's size in both scalars: what it
// checks is the other architecture (FMA contraction, NEON packets, alignment), not every N,
// which this host's release build runs (each (scalar, N) pair costs CPU time to compile).
using Cases = ::testing::Types<Case<float, 3>, Case<double, 3>>;
#else
// Both scalars at the product's size, and the extremes N = 1 (no off-diagonal M, no carry
// between joints) and N = 7 (the largest chain) once each; the random chains are
// non-orthogonal. The firmware instantiation library compiles every (scalar, N) pair.
using Cases = ::testing::Types<Case<float, 1>, Case<float, 3>, Case<double, 3>, Case<double, 7>>;
#endif
TYPED_TEST_SUITE(Dynamics, Cases, gimbal::test::CaseNames);

// eq 73a: M is symmetric positive definite and 1/2 qd^T M qd is the links' kinetic energy
// (eq 38, twists from eq 20 in double) on a resting base.
TYPED_TEST(Dynamics, MassMatrixIsSymmetricPositiveDefiniteKineticEnergy) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  Rng rng(300 + N);
  for (int im = 0; im < kModels; ++im) {
    const Model<S, N> ms = test::random_model<N>(rng).template cast<S>();
    const Model<double, N> md = ms.template cast<double>();
    for (int is = 0; is < kStates; ++is) {
      const State<S, N> ss = test::random_state<N>(rng).template cast<S>();
      const State<double, N> sd = ss.template cast<double>();
      Data<S, N> data;
      const MatN<S, N>& M = mass_matrix<S, N>(ms, data, ss.q);
      EXPECT_EQ(&M, &data.M);
      EXPECT_TRUE((M.transpose() == M)) << "not exactly symmetric";
      EXPECT_GT(eigenvalues(M.template cast<double>()).minCoeff(), 0.0);
      const double T = test::kinetic_energy<N>(md, sd.q, sd.qd);
      EXPECT_TRUE(near(0.5 * double(ss.qd.dot(M * ss.qd)), T, Tol<S>::exact, 0.0));
    }
  }
}

// eq 72-73: rnea(q, qd, 0) = c + g = bias_torque on a moving base without friction, and
// rnea(q, qd, 0) = bias + friction with friction.
TYPED_TEST(Dynamics, RneaAtZeroAccelerationIsBias) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  Rng rng(310 + N);
  for (int im = 0; im < kModels; ++im) {
    test::ModelOptions opt;
    opt.friction = im % 2 == 1;
    const Model<S, N> ms = test::random_model<N>(rng, opt).template cast<S>();
    for (int is = 0; is < kStates; ++is) {
      const State<S, N> ss = test::random_state<N>(rng).template cast<S>();
      Data<S, N> data;
      const VecN<S, N> tau = rnea<S, N>(ms, data, ss.base, ss.q, ss.qd, VecN<S, N>::Zero());
      const VecN<S, N>& b = bias_torque<S, N>(ms, data, ss.base, ss.q, ss.qd);
      EXPECT_EQ(&b, &data.bias);
      EXPECT_TRUE(near(tau, VecN<S, N>(b + friction_torque<S, N>(ms, ss.qd)), Tol<S>::exact));
      if (!opt.friction) {
        EXPECT_TRUE(near(tau, b, Tol<S>::exact));
      }
    }
  }
}

// eq 72 and 107-109: the rate loop's rigid_body_torque, on the joint transforms forward_kinematics
// left in data.joint, is M(q) qdd + c + g (the composite-rigid-body M, bias by rnea), with
// friction left out even where the model has it; it leaves data.base_wrench and the per-link
// buffers alone.
TYPED_TEST(Dynamics, RigidBodyTorqueIsMassMatrixTimesQddPlusBias) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  Rng rng(315 + N);
  for (int im = 0; im < kModels; ++im) {
    test::ModelOptions opt;
    opt.friction = im % 2 == 0;
    const Model<S, N> ms = test::random_model<N>(rng, opt).template cast<S>();
    for (int is = 0; is < kStates; ++is) {
      const State<S, N> ss = test::random_state<N>(rng).template cast<S>();
      Data<S, N> ref;
      const VecN<S, N> expected = mass_matrix<S, N>(ms, ref, ss.q) * ss.qdd + bias_torque<S, N>(ms, ref, ss.base, ss.q, ss.qd);
      Data<S, N> data;
      data.base_wrench.setConstant(S(7));
      data.wrench[0].setConstant(S(5));
      forward_kinematics<S, N>(ms, data, ss.q);
      const VecN<S, N>& tau = rigid_body_torque<S, N>(ms, data, ss.base, ss.qd, ss.qdd);
      EXPECT_EQ(&tau, &data.tau);
      EXPECT_TRUE(near(tau, expected, Tol<S>::exact)) << "model " << im << " state " << is;
      EXPECT_EQ(data.base_wrench, Vec6<S>::Constant(S(7)));
      EXPECT_EQ(data.wrench[0], Vec6<S>::Constant(S(5)));
    }
  }
}

// eq 72: column i of M is rnea(qdd = e_i) - rnea(qdd = 0) (moving base, friction and tip wrench
// cancel in the difference).
TYPED_TEST(Dynamics, MassMatrixColumnsFromRneaDifferences) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  Rng rng(320 + N);
  for (int im = 0; im < kModels; ++im) {
    test::ModelOptions opt;
    opt.friction = true;
    const Model<S, N> ms = test::random_model<N>(rng, opt).template cast<S>();
    for (int is = 0; is < kStates; ++is) {
      test::StateOptions so;
      so.tip = true;
      const State<S, N> ss = test::random_state<N>(rng, so).template cast<S>();
      Data<S, N> data;
      const VecN<S, N> t0 = rnea<S, N>(ms, data, ss.base, ss.q, ss.qd, VecN<S, N>::Zero(), ss.tip);
      MatN<S, N> Mr;
      for (int i = 0; i < N; ++i)
        Mr.col(i) = rnea<S, N>(ms, data, ss.base, ss.q, ss.qd, VecN<S, N>::Unit(i), ss.tip) - t0;
      const MatN<S, N> M = mass_matrix<S, N>(ms, data, ss.q);
      // double: relative to max |M_ij|; float: the rounding of the difference follows |tau| ~ 30 N m
      const double floor = std::is_same_v<S, double> ? 0.0 : test::max_abs(t0);
      EXPECT_TRUE(near(Mr, M, Tol<S>::exact, floor));
    }
  }
}

// eq 74-75: forward_dynamics then rnea returns tau, rnea then forward_dynamics returns qdd, on a
// moving base with friction and tip wrench.
TYPED_TEST(Dynamics, ForwardDynamicsInvertsRnea) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  Rng rng(330 + N);
  for (int im = 0; im < kModels; ++im) {
    test::ModelOptions opt;
    opt.friction = true;
    const Model<S, N> ms = test::random_model<N>(rng, opt).template cast<S>();
    for (int is = 0; is < kStates; ++is) {
      test::StateOptions so;
      so.tip = true;
      const State<S, N> ss = test::random_state<N>(rng, so).template cast<S>();
      Data<S, N> data;
      const VecN<S, N> qdd = forward_dynamics<S, N>(ms, data, ss.base, ss.q, ss.qd, ss.tau, ss.tip);
      EXPECT_TRUE((qdd == data.qdd));
      // tau - (c + g + friction - J^T F) cancels terms of ~30 N m: relative to them
      const double bias = test::max_abs(rnea<S, N>(ms, data, ss.base, ss.q, ss.qd, VecN<S, N>::Zero(), ss.tip));
      EXPECT_TRUE(near(rnea<S, N>(ms, data, ss.base, ss.q, ss.qd, qdd, ss.tip), ss.tau, Tol<S>::exact, 1.0 + bias));
      const VecN<S, N> tau = rnea<S, N>(ms, data, ss.base, ss.q, ss.qd, ss.qdd, ss.tip);
      const VecN<S, N> qdd2 = forward_dynamics<S, N>(ms, data, ss.base, ss.q, ss.qd, tau, ss.tip);
      if constexpr (std::is_same_v<S, double>) {
        EXPECT_TRUE(near(qdd2, ss.qdd, Tol<S>::solve));
      } else {
        // float: qdd = M^{-1} (tau - b) recovers qdd ~ 5 rad/s^2 from terms of |b| ~ 30 N m; the
        // natural error scale is eps (|b| / lambda_min(M) + cond(M) |qdd|)
        const Eigen::VectorXd ev = eigenvalues(data.M.template cast<double>());
        const double natural = bias / ev.minCoeff() + ev.maxCoeff() / ev.minCoeff() * test::max_abs(ss.qdd);
        EXPECT_TRUE(near(qdd2, ss.qdd, Tol<S>::solve, natural));
      }
    }
  }
}

// Fixed base: d/dt (1/2 qd^T M qd) = qd^T (tau - g) along q(t) = q0 + qd0 t + qdd t^2 / 2
// (central differences of the energy in double at several times).
TYPED_TEST(Dynamics, PowerBalanceFixedBase) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  Rng rng(340 + N);
  for (int im = 0; im < kModels; ++im) {
    const Model<S, N> ms = test::random_model<N>(rng).template cast<S>();
    const Model<double, N> md = ms.template cast<double>();
    const State<S, N> s0 = test::random_state<N>(rng).template cast<S>();
    const State<double, N> sd = s0.template cast<double>();
    const BaseMotion<S> base = resting<S>(s0.base.pose);
    Data<double, N> dd;
    auto energy = [&](double t) {
      const VecN<double, N> q = sd.q + sd.qd * t + sd.qdd * (t * t / 2), qd = sd.qd + sd.qdd * t;
      return 0.5 * qd.dot(mass_matrix<double, N>(md, dd, q) * qd);
    };
    for (double t : {0.0, 0.05, 0.1, 0.2, 0.3}) {
      const VecN<S, N> q = (sd.q + sd.qd * t + sd.qdd * (t * t / 2)).template cast<S>();
      const VecN<S, N> qd = (sd.qd + sd.qdd * t).template cast<S>();
      Data<S, N> data;
      const VecN<S, N> tau = rnea<S, N>(ms, data, base, q, qd, s0.qdd);
      const VecN<S, N> g = gravity_torque<S, N>(ms, data, base.pose.R, q);
      const double power = double(qd.dot(VecN<S, N>(tau - g)));
      const double dEdt = (energy(t + kStep) - energy(t - kStep)) / (2 * kStep);
      EXPECT_TRUE(near(power, dEdt, Tol<S>::fd, 1.0)) << "t = " << t;
    }
  }
}

// Mdot - 2C is skew-symmetric, C_kj = sum_i Gamma_ijk qd_i with the Christoffel symbols of
// finite-differenced M (double), and C qd = c for a fixed base without gravity.
TYPED_TEST(Dynamics, ChristoffelSymbols) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  Rng rng(350 + N);
  for (int im = 0; im < kModels; ++im) {
    Model<double, N> m0 = test::random_model<N>(rng);
    m0.gravity.setZero();
    const Model<S, N> ms = m0.template cast<S>();
    const Model<double, N> md = ms.template cast<double>();
    for (int is = 0; is < kStates; ++is) {
      const State<S, N> ss = test::random_state<N>(rng).template cast<S>();
      const State<double, N> sd = ss.template cast<double>();
      Data<double, N> dd;
      std::array<MatN<double, N>, std::size_t(N)> dM;  // dM[k] = dM/dq_k
      for (int k = 0; k < N; ++k) {
        const VecN<double, N> e = kStep * VecN<double, N>::Unit(k);
        const MatN<double, N> Mp = mass_matrix<double, N>(md, dd, VecN<double, N>(sd.q + e));
        const MatN<double, N> Mm = mass_matrix<double, N>(md, dd, VecN<double, N>(sd.q - e));
        dM[std::size_t(k)] = (Mp - Mm) / (2 * kStep);
      }
      auto dMdq = [&](int k, int a, int b) { return dM[std::size_t(k)](a, b); };
      MatN<double, N> C = MatN<double, N>::Zero(), Mdot = MatN<double, N>::Zero();
      for (int k = 0; k < N; ++k)
        for (int j = 0; j < N; ++j)
          for (int i = 0; i < N; ++i) {
            C(k, j) += 0.5 * (dMdq(i, k, j) + dMdq(j, k, i) - dMdq(k, i, j)) * sd.qd(i);
            Mdot(k, j) += dMdq(i, k, j) * sd.qd(i);
          }
      const MatN<double, N> Nsk = Mdot - 2 * C;
      EXPECT_TRUE(near(MatN<double, N>(Nsk + Nsk.transpose()), MatN<double, N>::Zero(), Tol<double>::fd,
                       test::max_abs(Mdot)));
      Data<S, N> data;
      const VecN<S, N> c = bias_torque<S, N>(ms, data, resting<S>(ss.base.pose), ss.q, ss.qd);
      EXPECT_TRUE(near(c, VecN<double, N>(C * sd.qd), Tol<S>::fd));
    }
  }
}

// eq 41 (corrected): the wrench the vehicle applies to the base balances the rate of change
// of the total momentum h_0 = G_0 V_0 + sum Ad_{g_{0,i}}^{-T} G_i V_i in the moving base frame,
// dh_0/dt - ad_{V_0}^T h_0 = F_vehicle + gravity + Ad_{g_{0t}}^{-T} F_tip, with the link twists
// taken from data.twist (joint frames, mapped to the COM frames by Ad_{T_i}) and the
// derivative by central differences in double along q(t) = q + qd t + qdd t^2 / 2,
// V_0(t) = V_0 + t V0-dot.
TYPED_TEST(Dynamics, BaseWrenchBalancesMomentum) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  Rng rng(360 + N);
  for (int im = 0; im < kModels; ++im) {
    test::ModelOptions opt;
    opt.friction = true;  // joint friction is internal: it must not change the base wrench
    const Model<S, N> ms = test::random_model<N>(rng, opt).template cast<S>();
    const Model<double, N> md = ms.template cast<double>();
    for (int is = 0; is < kStates; ++is) {
      test::StateOptions so;
      so.tip = true;
      const State<S, N> ss = test::random_state<N>(rng, so).template cast<S>();
      const State<double, N> sd = ss.template cast<double>();
      Data<double, N> dd;
      auto momentum = [&](double t) {
        const VecN<double, N> q = sd.q + sd.qd * t + sd.qdd * (t * t / 2), qd = sd.qd + sd.qdd * t;
        BaseMotion<double> b = sd.base;
        b.twist = sd.base.twist + t * sd.base.twist_dot;
        rnea<double, N>(md, dd, b, q, qd, sd.qdd);
        forward_kinematics<double, N>(md, dd, q);
        Vec6<double> h = md.base_inertia * b.twist;
        for (int i = 0; i < N; ++i) {
          const auto k = static_cast<std::size_t>(i);
          const SE3<double>& T = md.joint_frame[k];             // g_{i,J_i}
          const Vec6<double> Vi = se3::Ad_apply<double>(T, dd.twist[k]);  // twist in {i}
          const SE3<double> g0i = dd.link[k] * T.inverse();       // g_{0,i}
          h += se3::Ad_inverse_transpose_apply<double>(g0i, Vec6<double>(link_inertia<double, N>(md, i) * Vi));
        }
        return h;
      };
      const Vec6<double> h0 = momentum(0.0);
      const Vec6<double> hdot = (momentum(kStep) - momentum(-kStep)) / (2 * kStep);
      // gravity on the base (about its origin) and on the links (at their COMs), in {0}
      const Mat3<double> R0 = sd.base.pose.R;
      Vec6<double> grav;
      grav << Vec3<double>::Zero(), R0.transpose() * md.gravity;
      Vec6<double> Fg = md.base_inertia * grav;
      const test::Frames<N> g = test::com_frames<N>(md, sd.q);
      for (int i = 0; i < N; ++i) {
        const SE3<double>& g0i = g[std::size_t(i)];
        Vec6<double> f;
        f << Vec3<double>::Zero(), md.mass(i) * (g0i.R.transpose() * (R0.transpose() * md.gravity));
        Fg += se3::Ad_inverse_transpose_apply<double>(g0i, f);
      }
      const Vec6<double> Ftip = se3::Ad_inverse_transpose_apply<double>(test::tool_frame<N>(md, sd.q), sd.tip);
      const Vec6<double> ref =
          hdot - se3::ad_transpose_apply<double>(sd.base.twist, h0) - Fg - Ftip;
      Data<S, N> data;
      rnea<S, N>(ms, data, ss.base, ss.q, ss.qd, ss.qdd, ss.tip);
      EXPECT_TRUE(near(data.base_wrench, ref, Tol<S>::fd));
    }
  }
}

// At rest (V_0 = 0, V0-dot = 0, qd = 0, qdd = 0) the vehicle carries the total weight:
// base_wrench = -[sum c_j x m_j g_0; m_total g_0] with g_0 = R_0^T g and c_j the COMs in {0}.
TYPED_TEST(Dynamics, StaticBaseWrenchIsTotalWeight) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  Rng rng(370 + N);
  for (int im = 0; im < kModels; ++im) {
    const Model<S, N> ms = test::random_model<N>(rng).template cast<S>();
    const Model<double, N> md = ms.template cast<double>();
    for (int is = 0; is < kStates; ++is) {
      const State<S, N> ss = test::random_state<N>(rng).template cast<S>();
      const State<double, N> sd = ss.template cast<double>();
      const Vec3<double> g0 = sd.base.pose.R.transpose() * md.gravity;
      const double m0 = test::base_mass(md.base_inertia);
      double mtot = m0;
      Vec3<double> moment = test::base_com(md.base_inertia).cross(m0 * g0);
      const test::Frames<N> g = test::com_frames<N>(md, sd.q);
      for (int i = 0; i < N; ++i) {
        mtot += md.mass(i);
        moment += g[std::size_t(i)].p.cross(md.mass(i) * g0);
      }
      Vec6<double> ref;
      ref << -moment, -mtot * g0;
      Data<S, N> data;
      rnea<S, N>(ms, data, resting<S>(ss.base.pose), ss.q, VecN<S, N>::Zero(), VecN<S, N>::Zero());
      EXPECT_TRUE(near(data.base_wrench, ref, Tol<S>::fd));
      // and the joints hold the links up: tau = g(q)
      EXPECT_TRUE(near(data.tau, gravity_torque<S, N>(ms, data, ss.base.pose.R, ss.q), Tol<S>::exact));
    }
  }
}

// eq 72: the tip wrench enters as tau -= J^T F_tip (J the body Jacobian in {t}); the base
// then carries -Ad_{g_{0t}}^{-T} F_tip more.
TYPED_TEST(Dynamics, TipWrenchEntersAsJacobianTranspose) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  Rng rng(380 + N);
  for (int im = 0; im < kModels; ++im) {
    const Model<S, N> ms = test::random_model<N>(rng).template cast<S>();
    for (int is = 0; is < kStates; ++is) {
      test::StateOptions so;
      so.tip = true;
      const State<S, N> ss = test::random_state<N>(rng, so).template cast<S>();
      Data<S, N> data;
      const VecN<S, N> t0 = rnea<S, N>(ms, data, ss.base, ss.q, ss.qd, ss.qdd);
      const Vec6<S> w0 = data.base_wrench;
      const VecN<S, N> t1 = rnea<S, N>(ms, data, ss.base, ss.q, ss.qd, ss.qdd, ss.tip);
      const Vec6<S> w1 = data.base_wrench;
      forward_kinematics<S, N>(ms, data, ss.q);
      const Mat6N<S, N> J = body_jacobian<S, N>(ms, data);
      const double scale = 1.0 + test::max_abs(t0);  // rounding of the difference follows |tau|
      EXPECT_TRUE(near(VecN<S, N>(t1 - t0), VecN<S, N>(-(J.transpose() * ss.tip)), Tol<S>::exact * scale));
      EXPECT_TRUE(near(Vec6<S>(w1 - w0), Vec6<S>(-se3::Ad_inverse_transpose_apply<S>(data.tool, ss.tip)),
                       Tol<S>::exact * (1.0 + test::max_abs(w0))));
    }
  }
}

// friction_torque = viscous qd + coulomb sign(qd): opposes the motion, zero at rest, and
// rnea adds exactly it.
TYPED_TEST(Dynamics, FrictionTorqueSigns) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  Rng rng(390 + N);
  test::ModelOptions opt;
  opt.friction = true;
  const Model<S, N> ms = test::random_model<N>(rng, opt).template cast<S>();
  Model<S, N> frictionless = ms;
  frictionless.viscous.setZero();
  frictionless.coulomb.setZero();
  for (int is = 0; is < 50; ++is) {
    State<S, N> ss = test::random_state<N>(rng).template cast<S>();
    if (is % 5 == 0) ss.qd(is % N) = S(0);
    const VecN<S, N> f = friction_torque<S, N>(ms, ss.qd);
    for (int i = 0; i < N; ++i) {
      const S v = ss.qd(i);
      if (v > S(0)) {
        EXPECT_TRUE(near(double(f(i)), double(ms.viscous(i) * v + ms.coulomb(i)), Tol<S>::exact));
        EXPECT_GT(f(i), S(0));
      } else if (v < S(0)) {
        EXPECT_TRUE(near(double(f(i)), double(ms.viscous(i) * v - ms.coulomb(i)), Tol<S>::exact));
        EXPECT_LT(f(i), S(0));
      } else {
        EXPECT_EQ(f(i), S(0));
      }
    }
    EXPECT_GE(ss.qd.dot(f), S(0));  // dissipative
    if (!ss.qd.isZero(S(0))) {
      EXPECT_GT(ss.qd.dot(f), S(0));
    }
    Data<S, N> data;
    const VecN<S, N> with = rnea<S, N>(ms, data, ss.base, ss.q, ss.qd, ss.qdd);
    const VecN<S, N> without = rnea<S, N>(frictionless, data, ss.base, ss.q, ss.qd, ss.qdd);
    EXPECT_TRUE(near(VecN<S, N>(with - without), f, Tol<S>::exact * (1.0 + test::max_abs(without))));
  }
  EXPECT_TRUE((friction_torque<S, N>(ms, VecN<S, N>::Zero()) == VecN<S, N>::Zero()));
}

// eq 73c: gravity_torque = rnea with the base at rest and no joint motion, = the gradient of the
// potential energy (central differences in double), and 0 without gravity.
TYPED_TEST(Dynamics, GravityTorque) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  Rng rng(400 + N);
  for (int im = 0; im < kModels; ++im) {
    test::ModelOptions opt;
    opt.friction = true;  // no effect at qd = 0
    const Model<S, N> ms = test::random_model<N>(rng, opt).template cast<S>();
    const Model<double, N> md = ms.template cast<double>();
    for (int is = 0; is < kStates; ++is) {
      const State<S, N> ss = test::random_state<N>(rng).template cast<S>();
      const State<double, N> sd = ss.template cast<double>();
      Data<S, N> data;
      const VecN<S, N> g = gravity_torque<S, N>(ms, data, ss.base.pose.R, ss.q);
      EXPECT_TRUE((g == data.gravity));
      const VecN<S, N> z = VecN<S, N>::Zero();
      EXPECT_TRUE(near(rnea<S, N>(ms, data, resting<S>(ss.base.pose), ss.q, z, z), g, Tol<S>::exact));
      EXPECT_TRUE(near(bias_torque<S, N>(ms, data, resting<S>(ss.base.pose), ss.q, z), g, Tol<S>::exact));
      VecN<double, N> dU;
      for (int i = 0; i < N; ++i) {
        const VecN<double, N> e = kStep * VecN<double, N>::Unit(i);
        dU(i) = (test::potential_energy<N>(md, sd.base.pose, VecN<double, N>(sd.q + e)) -
                 test::potential_energy<N>(md, sd.base.pose, VecN<double, N>(sd.q - e))) /
                (2 * kStep);
      }
      EXPECT_TRUE(near(g, dU, Tol<S>::fd));
    }
    Model<S, N> weightless = ms;
    weightless.gravity.setZero();
    Data<S, N> data;
    EXPECT_TRUE((gravity_torque<S, N>(weightless, data, Mat3<S>::Identity(), VecN<S, N>::Ones()) == VecN<S, N>::Zero()));
  }
}

}  // namespace
