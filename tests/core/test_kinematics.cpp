// Kinematics of firmware/core/kinematics.hpp on random chains, N = 1, 3, 6, 7, float and
// double: forward kinematics against the seed's product of exponentials in the tool frame
// (eq 3), the body Jacobian against eq 8 and against central differences of the forward
// kinematics (and the tick's fused tool_kinematics against both), its time derivative and its
// product with the joint rates, the tool twist on a moving base (eq 7, 102) and the
// derivative of the base rate seen in the tool frame (eq 106).
//
// References are computed in double on the model and state the S-typed code sees (cast to S
// and back); finite differences are always taken in double.
#include "core/kinematics.hpp"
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

// Tolerances, relative to max(|reference|, 1) (lengths ~0.5 m, rates ~2 rad/s).
template <typename S> struct Tol;
template <> struct Tol<double> {
  static constexpr double closed_form = 1e-13;  // vs eq 3 / eq 8 with series exponentials
  static constexpr double fd = 1e-8;            // vs central differences, h = 1e-5
};
template <> struct Tol<float> {
  static constexpr double closed_form = 5e-6;   // float code vs double reference
  static constexpr double fd = 1e-5;
};

constexpr double kStep = 1e-5;  // central-difference step [rad], [s]
constexpr int kModels = 8, kStates = 8;

/// Revolute chains, and every other model with helical screws (pitch up to 5 cm/rad) so that
/// the general screw of eq 18 is covered too.
test::ModelOptions options(int im) {
  test::ModelOptions o;
  o.pitch = im % 2 ? 0.05 : 0.0;
  return o;
}

template <int N> SE3<double> fk(const Model<double, N>& m, const VecN<double, N>& q) {
  Data<double, N> d;
  return forward_kinematics<double, N>(m, d, q);
}
template <int N> Mat6N<double, N> jacobian(const Model<double, N>& m, const VecN<double, N>& q) {
  Data<double, N> d;
  forward_kinematics<double, N>(m, d, q);
  return body_jacobian<double, N>(m, d);
}
/// vee(g^{-1} dg/dt) by central differences of a curve g(t) around t = 0.
template <typename F> Vec6<double> body_velocity_fd(F&& g) {
  const SE3<double> gi = g(0.0).inverse();
  return (se3::log<double>(gi * g(kStep)) - se3::log<double>(gi * g(-kStep))) / (2 * kStep);
}

/// The seed's screws in the tool frame, A_{t_i} = Ad_{g_{i,t}(0)}^{-1} A_{b_i} (eq 2, 13), and
/// g_{0t}(0), from the model's home transforms.
template <int N> struct ToolFrameScrews {
  Mat6N<double, N> A;
  SE3<double> g0t0;
  explicit ToolFrameScrews(const Model<double, N>& m) {
    SE3<double> g_it = m.tool;  // g_{i,t}(0)
    for (int i = N - 1; i >= 0; --i) {
      A.col(i) = test::inverse(se3::Ad<double>(g_it)) * m.screw.col(i);
      g_it = m.home[static_cast<std::size_t>(i)] * g_it;
    }
    g0t0 = g_it;
  }
};

template <typename C> class Kinematics : public ::testing::Test {};
#ifdef GIMBAL_TEST_PRODUCT_SIZES
// The aarch64 leg (GIMBAL_TEST_PRODUCT_SIZES) runs the product's size in both scalars: what it
// checks is the other architecture (FMA contraction, NEON packets, alignment), not every N,
// which this host's release build runs (each (scalar, N) pair costs CPU time to compile).
using Cases = ::testing::Types<Case<float, 3>, Case<double, 3>>;
#else
// Both scalars at the product's size, and the extremes N = 1 and N = 7 once each (the other
// scalar than the dynamics suite's); the random chains are non-orthogonal. The firmware
// instantiation library compiles every (scalar, N) pair.
using Cases = ::testing::Types<Case<double, 1>, Case<float, 3>, Case<double, 3>, Case<float, 7>>;
#endif
TYPED_TEST_SUITE(Kinematics, Cases, gimbal::test::CaseNames);

// Model::finalize: joint frames T_i = g_{i,J_i} are proper rotations with z along xi_i and the
// origin on the joint axis; an unfinalised model poisons the results with NaN.
TYPED_TEST(Kinematics, FinalizeBuildsJointFrames) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  Rng rng(190 + N);
  for (int im = 0; im < kModels; ++im) {
    const Model<S, N> ms = test::random_model<N>(rng, options(im)).template cast<S>();
    for (int i = 0; i < N; ++i) {
      const SE3<S>& T = ms.joint_frame[static_cast<std::size_t>(i)];
      const Vec3<S> xi = ms.screw.col(i).template head<3>(), u = ms.screw.col(i).template tail<3>();
      EXPECT_TRUE(near(Mat3<S>(T.R.transpose() * T.R), Mat3<S>::Identity(), Tol<S>::closed_form));
      EXPECT_TRUE(near(double(T.R.determinant()), 1.0, Tol<S>::closed_form));
      EXPECT_TRUE(near(T.R.col(2), xi, Tol<S>::closed_form));
      // a point r on the axis satisfies u = r x xi + h xi, h = xi . u
      EXPECT_TRUE(near(Vec3<S>(T.p.cross(xi) + xi.dot(u) * xi), u, Tol<S>::closed_form));
      EXPECT_TRUE(near(double(ms.pitch(i)), double(xi.dot(u)), Tol<S>::closed_form));
    }
  }
  Model<S, N> raw;  // parameters set, finalize() not called
  raw.screw.row(2).setOnes();
  raw.mass.setOnes();
  Data<S, N> data;
  forward_kinematics<S, N>(raw, data, VecN<S, N>::Zero());
  EXPECT_FALSE(data.tool.p.allFinite());
}

// eq 3: g_{0t}(q) = g_{0t}(0) exp(hat(A_{t_1}) q_1) ... exp(hat(A_{t_N}) q_N), and eq 18 for the links.
TYPED_TEST(Kinematics, ForwardKinematicsIsProductOfExponentials) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  Rng rng(200 + N);
  for (int im = 0; im < kModels; ++im) {
    const Model<S, N> ms = test::random_model<N>(rng, options(im)).template cast<S>();
    const Model<double, N> md = ms.template cast<double>();
    const ToolFrameScrews<N> t(md);
    for (int is = 0; is < kStates; ++is) {
      const VecN<S, N> q = rng.vec<N>(-3.2, 3.2).template cast<S>();
      const VecN<double, N> qd = q.template cast<double>();
      Mat4<double> g = se3::matrix<double>(t.g0t0);
      for (int i = 0; i < N; ++i) g = g * test::expm<4>(se3::hat<double>(Vec6<double>(t.A.col(i) * qd(i))));
      Data<S, N> data;
      const SE3<S>& tool = forward_kinematics<S, N>(ms, data, q);
      EXPECT_TRUE(near(se3::matrix<S>(tool), g, Tol<S>::closed_form));
      EXPECT_EQ(&tool, &data.tool);
      // The tick's one backward pass (tool_kinematics) gives the same g_{0t}.
      Data<S, N> fused;
      const SE3<S>& tool_fused = tool_kinematics<S, N>(ms, fused, q);
      EXPECT_EQ(&tool_fused, &fused.tool);
      EXPECT_TRUE(near(se3::matrix<S>(tool_fused), g, Tol<S>::closed_form));
      // eq 18: g_{0,i} = prod_j g_{j-1,j}(0) exp(hat(A_{b_j}) q_j); data.link holds the joint
      // frames g_{0,J_i} = g_{0,i} T_i (T_i = model.joint_frame).
      Mat4<double> gi = Mat4<double>::Identity();
      for (int i = 0; i < N; ++i) {
        const auto k = static_cast<std::size_t>(i);
        gi = gi * se3::matrix<double>(md.home[k]) *
             test::expm<4>(se3::hat<double>(Vec6<double>(md.screw.col(i) * qd(i))));
        EXPECT_TRUE(near(se3::matrix<S>(data.link[k]), Mat4<double>(gi * se3::matrix<double>(md.joint_frame[k])),
                         Tol<S>::closed_form))
            << "link " << i;
      }
    }
  }
}

// eq 8: J^b = [Ad^{-1}_{exp(A_{t_2} q_2)...exp(A_{t_N} q_N)} A_{t_1}, ..., A_{t_N}]; J_omega (eq 103) its top rows.
TYPED_TEST(Kinematics, BodyJacobianIsEq8) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  Rng rng(210 + N);
  for (int im = 0; im < kModels; ++im) {
    const Model<S, N> ms = test::random_model<N>(rng, options(im)).template cast<S>();
    const Model<double, N> md = ms.template cast<double>();
    const ToolFrameScrews<N> t(md);
    for (int is = 0; is < kStates; ++is) {
      const VecN<S, N> q = rng.vec<N>(-3.2, 3.2).template cast<S>();
      const VecN<double, N> qd = q.template cast<double>();
      Mat6N<double, N> J;
      Mat4<double> tail = Mat4<double>::Identity();  // exp(A_{t_{i+1}} q_{i+1}) ... exp(A_{t_N} q_N)
      for (int i = N - 1; i >= 0; --i) {
        J.col(i) = test::inverse(se3::Ad<double>(se3::from_matrix<double>(tail))) * t.A.col(i);
        tail = test::expm<4>(se3::hat<double>(Vec6<double>(t.A.col(i) * qd(i)))) * tail;
      }
      Data<S, N> data;
      forward_kinematics<S, N>(ms, data, q);
      const Mat6N<S, N>& Jb = body_jacobian<S, N>(ms, data);
      EXPECT_EQ(&Jb, &data.body_jacobian);
      EXPECT_TRUE(near(Jb, J, Tol<S>::closed_form));
      EXPECT_TRUE((angular_jacobian<S, N>(data) == Jb.template topRows<3>()));
      Data<S, N> fused;
      tool_kinematics<S, N>(ms, fused, q);
      EXPECT_TRUE(near(fused.body_jacobian, J, Tol<S>::closed_form));
    }
  }
}

// Column i of J^b is vee(g^{-1} dg/dq_i), by central differences of the forward kinematics.
TYPED_TEST(Kinematics, BodyJacobianMatchesFiniteDifferences) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  Rng rng(220 + N);
  for (int im = 0; im < kModels; ++im) {
    const Model<S, N> ms = test::random_model<N>(rng, options(im)).template cast<S>();
    const Model<double, N> md = ms.template cast<double>();
    for (int is = 0; is < kStates; ++is) {
      const VecN<S, N> q = rng.vec<N>(-3.2, 3.2).template cast<S>();
      const VecN<double, N> qd = q.template cast<double>();
      Mat6N<double, N> J;
      for (int i = 0; i < N; ++i)
        J.col(i) = body_velocity_fd(
            [&](double h) { return fk<N>(md, VecN<double, N>(qd + h * VecN<double, N>::Unit(i))); });
      Data<S, N> data;
      forward_kinematics<S, N>(ms, data, q);
      EXPECT_TRUE(near(body_jacobian<S, N>(ms, data), J, Tol<S>::fd));
    }
  }
}

// d/dt J^b along q(t) = q + qd t, by central differences; J_omega-dot (eq 105) its top rows.
TYPED_TEST(Kinematics, BodyJacobianDerivativeMatchesFiniteDifferences) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  Rng rng(230 + N);
  for (int im = 0; im < kModels; ++im) {
    const Model<S, N> ms = test::random_model<N>(rng, options(im)).template cast<S>();
    const Model<double, N> md = ms.template cast<double>();
    for (int is = 0; is < kStates; ++is) {
      const State<S, N> ss = test::random_state<N>(rng).template cast<S>();
      const State<double, N> sd = ss.template cast<double>();
      const Mat6N<double, N> Jdot =
          (jacobian<N>(md, VecN<double, N>(sd.q + kStep * sd.qd)) - jacobian<N>(md, VecN<double, N>(sd.q - kStep * sd.qd))) /
          (2 * kStep);
      Data<S, N> data;
      forward_kinematics<S, N>(ms, data, ss.q);
      body_jacobian<S, N>(ms, data);
      const Mat6N<S, N>& Jd = body_jacobian_derivative<S, N>(data, ss.qd);
      EXPECT_EQ(&Jd, &data.body_jacobian_dot);
      EXPECT_TRUE(near(Jd, Jdot, Tol<S>::fd));
      EXPECT_TRUE((angular_jacobian_derivative<S, N>(data) == Jd.template topRows<3>()));
      // The rate loop's J_omega-dot qd and J_omega qd without the matrix.
      Vec3<S> jd_qd, j_qd;
      angular_jacobian_derivative_apply<S, N>(data, ss.qd, jd_qd, j_qd);
      EXPECT_TRUE(near(jd_qd, Vec3<double>(Jdot.template topRows<3>() * sd.qd), Tol<S>::fd));
      EXPECT_TRUE(near(j_qd, Vec3<double>(jacobian<N>(md, sd.q).template topRows<3>() * sd.qd), Tol<S>::closed_form));
    }
  }
}

// eq 7: V_{b_t} = Ad_{g_{0t}}^{-1} V_{b_0} + J^b qd, against vee(g_t^{-1} dg_t/dt) with a moving
// base g_0(t) = g_0 exp(t V_0) and q(t) = q + qd t; eq 102 is its angular part.
TYPED_TEST(Kinematics, ToolTwistMatchesFiniteDifferences) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  Rng rng(240 + N);
  for (int im = 0; im < kModels; ++im) {
    const Model<S, N> ms = test::random_model<N>(rng, options(im)).template cast<S>();
    const Model<double, N> md = ms.template cast<double>();
    for (int is = 0; is < kStates; ++is) {
      const State<S, N> ss = test::random_state<N>(rng).template cast<S>();
      const State<double, N> sd = ss.template cast<double>();
      const Vec6<double> V = body_velocity_fd([&](double h) {
        return sd.base.pose * se3::exp<double>(Vec6<double>(h * sd.base.twist)) *
               fk<N>(md, VecN<double, N>(sd.q + h * sd.qd));
      });
      Data<S, N> data;
      forward_kinematics<S, N>(ms, data, ss.q);
      body_jacobian<S, N>(ms, data);
      const Vec6<S> Vt = tool_twist<S, N>(data, ss.base.twist, ss.qd);
      EXPECT_TRUE(near(Vt, V, Tol<S>::fd));
      // eq 102: omega_{b_t} = J_omega qd + Ad_{R_{0t}}^{-1} omega_{b_0}
      const Vec3<S> w0 = ss.base.twist.template head<3>();
      const Vec3<S> wt = angular_jacobian<S, N>(data) * ss.qd + base_rate_in_tool<S, N>(data, w0);
      EXPECT_TRUE(near(wt, Vec3<double>(V.head<3>()), Tol<S>::fd));
      // the base-rate term alone: R_{0t}^T omega_{b_0} (R_{0t} from the double forward kinematics)
      EXPECT_TRUE(near(base_rate_in_tool<S, N>(data, w0),
                       Vec3<double>(fk<N>(md, sd.q).R.transpose() * sd.base.twist.template head<3>()),
                       Tol<S>::closed_form));
    }
  }
}

// eq 106: d/dt (R_{0t}^T omega_{b_0}) along q(t) = q + qd t, omega_{b_0}(t) = omega + t omega-dot.
TYPED_TEST(Kinematics, BaseRateInToolDerivativeMatchesFiniteDifferences) {
  using S = typename TypeParam::Scalar;
  constexpr int N = TypeParam::n;
  Rng rng(250 + N);
  for (int im = 0; im < kModels; ++im) {
    const Model<S, N> ms = test::random_model<N>(rng, options(im)).template cast<S>();
    const Model<double, N> md = ms.template cast<double>();
    for (int is = 0; is < kStates; ++is) {
      const State<S, N> ss = test::random_state<N>(rng).template cast<S>();
      const State<double, N> sd = ss.template cast<double>();
      const Vec3<double> w = sd.base.twist.template head<3>(), wdot = sd.base.twist_dot.template head<3>();
      auto f = [&](double h) -> Vec3<double> {
        return fk<N>(md, VecN<double, N>(sd.q + h * sd.qd)).R.transpose() * (w + h * wdot);
      };
      const Vec3<double> ref = (f(kStep) - f(-kStep)) / (2 * kStep);
      Data<S, N> data;
      forward_kinematics<S, N>(ms, data, ss.q);
      body_jacobian<S, N>(ms, data);
      const Vec3<S> got = base_rate_in_tool_derivative<S, N>(data, ss.qd, ss.base.twist.template head<3>(),
                                                             ss.base.twist_dot.template head<3>());
      EXPECT_TRUE(near(got, ref, Tol<S>::fd));
    }
  }
}

}  // namespace
