// Our core (firmware/core through the URDF loader of firmware/host) against the independent
// oracles: MuJoCo on a moving base, KDL on a fixed base with an arbitrary orientation.
// 1000 seeded random states per model and quantity: q in [-pi, pi], qd and qdd in [-3, 3],
// base orientation uniform, base twist and twist_dot entries in [-2, 2], tip wrench entries
// in [-2, 2].
//
// Conventions compared (identical on both sides, see oracle_types.hpp): base {0} = URDF root
// link frame, base twist [omega; v] in {0}, base wrench = what the vehicle applies to the root
// link ([moment; force] in {0} about its origin), tip wrench = what the environment applies to
// the tool link ([moment; force] in the tool-link frame), viscous damping from the URDF as
// +b qd in tau. Coulomb friction is zeroed in our model (the oracles have none).
//
// Bounds: double within kDouble (relative to the norm of the oracle's result); the float
// instantiation (model.cast<float>()) within kFloat of our double result (relative to its
// norm). The measured maxima are printed.
#include "core/dynamics.hpp"
#include "host/urdf_model.hpp"
#include "kdl_oracle.hpp"
#include "mujoco_oracle.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <memory>

namespace gimbal::oracle::test {
namespace {

constexpr int kStates = 1000;
constexpr double kDouble = 1e-9;
constexpr double kFloat = 5e-5;  // measured max 1.2e-5 (bias, gimbal_yrp)

template <int N> struct Core {
  explicit Core(const ModelCase& mc) : chain(host::load_urdf_file(source_path(mc.path))), md(chain.model<N>()) {
    md.coulomb.setZero();  // the oracles model viscous damping only
    mf = md.template cast<float>();
  }
  host::UrdfChain chain;
  Model<double, N> md;
  Model<float, N> mf;
  Data<double, N> dd;
  Data<float, N> df;
};

template <typename S> BaseMotion<S> base_motion(const State& s) {
  BaseMotion<double> b;
  b.pose.R = s.base_rotation();
  b.pose.p = s.base_position;
  b.twist = s.base_twist;
  b.twist_dot = s.base_twist_dot;
  BaseMotion<S> out;
  out.pose = b.pose.template cast<S>();
  out.twist = b.twist.template cast<S>();
  out.twist_dot = b.twist_dot.template cast<S>();
  return out;
}

struct MaxError {
  double value = 0;
  void add(double e) { value = std::max(value, e); }
};

void report(const char* model, const char* what, double e, double bound) {
  std::printf("%-15s %-34s max relative error %.2e (bound %.0e)\n", model, what, e, bound);
  EXPECT_LT(e, bound) << model << " " << what;
}

enum class Quantity { Rnea, MassMatrix, Bias, Gravity };

// Against MuJoCo, moving base.
template <int N> void vs_mujoco(const ModelCase& mc, Quantity what, std::uint64_t seed) {
  auto core = std::make_unique<Core<N>>(mc);
  ASSERT_EQ(core->chain.joint_names.size(), static_cast<size_t>(N));
  MujocoOracle mj(source_path(mc.path));
  ASSERT_EQ(core->chain.joint_names, mj.joint_names());
  ASSERT_EQ(core->chain.tool_link, mj.tool_link());
  Random r(seed);
  MaxError e, e_base, ef, ef_base;
  for (int k = 0; k < kStates; ++k) {
    const State s = random_moving_base_state(r, N);
    const VecN<double, N> q = s.q, qd = s.qd, qdd = s.qdd;
    const Vec6<double> tip = s.tip_wrench;
    const BaseMotion<double> bd = base_motion<double>(s);
    const BaseMotion<float> bf = base_motion<float>(s);
    const VecN<float, N> qf = q.template cast<float>(), qdf = qd.template cast<float>(), qddf = qdd.template cast<float>();
    switch (what) {
      case Quantity::Rnea: {
        Vector6d bw;
        const Eigen::VectorXd tau = mj.inverse_dynamics(s, &bw);
        rnea<double, N>(core->md, core->dd, bd, q, qd, qdd, tip);
        e.add(relative_error(core->dd.tau, tau));
        e_base.add(relative_error(core->dd.base_wrench, bw));
        rnea<float, N>(core->mf, core->df, bf, qf, qdf, qddf, tip.cast<float>());
        ef.add(relative_error(core->df.tau.template cast<double>(), core->dd.tau));
        ef_base.add(relative_error(core->df.base_wrench.template cast<double>(), core->dd.base_wrench));
        break;
      }
      case Quantity::MassMatrix:
        mass_matrix<double, N>(core->md, core->dd, q);
        e.add(relative_error(core->dd.M, mj.mass_matrix(s.q)));
        mass_matrix<float, N>(core->mf, core->df, qf);
        ef.add(relative_error(core->df.M.template cast<double>(), core->dd.M));
        break;
      case Quantity::Bias:
        bias_torque<double, N>(core->md, core->dd, bd, q, qd);
        e.add(relative_error(core->dd.bias, mj.bias(s)));
        bias_torque<float, N>(core->mf, core->df, bf, qf, qdf);
        ef.add(relative_error(core->df.bias.template cast<double>(), core->dd.bias));
        break;
      case Quantity::Gravity:
        gravity_torque<double, N>(core->md, core->dd, bd.pose.R, q);
        e.add(relative_error(core->dd.gravity, mj.gravity_torque(s.q, s.base_quaternion_wxyz, s.gravity)));
        gravity_torque<float, N>(core->mf, core->df, bf.pose.R, qf);
        ef.add(relative_error(core->df.gravity.template cast<double>(), core->dd.gravity));
        break;
    }
  }
  const char* names[] = {"rnea tau vs MuJoCo", "mass matrix vs MuJoCo", "bias c+g vs MuJoCo", "gravity vs MuJoCo"};
  const char* fnames[] = {"rnea tau float vs double", "mass matrix float vs double", "bias float vs double",
                          "gravity float vs double"};
  report(mc.name, names[static_cast<int>(what)], e.value, kDouble);
  report(mc.name, fnames[static_cast<int>(what)], ef.value, kFloat);
  if (what == Quantity::Rnea) {
    report(mc.name, "rnea base wrench vs MuJoCo", e_base.value, kDouble);
    report(mc.name, "rnea base wrench float vs double", ef_base.value, kFloat);
  }
}

// Against KDL, fixed base with an arbitrary orientation (twist 0). For rnea the base also
// accelerates linearly half of the time (KDL folds that into gravity).
template <int N> void vs_kdl(const ModelCase& mc, Quantity what, std::uint64_t seed) {
  auto core = std::make_unique<Core<N>>(mc);
  KdlOracle kdl(source_path(mc.path));
  ASSERT_EQ(core->chain.joint_names, kdl.joint_names());
  Random r(seed);
  MaxError e;
  for (int k = 0; k < kStates; ++k) {
    State s = random_fixed_base_state(r, N);
    if (k % 2 == 1) s.base_twist_dot.tail<3>() = r.uniform(3, -2, 2);
    const VecN<double, N> q = s.q, qd = s.qd, qdd = s.qdd;
    const BaseMotion<double> bd = base_motion<double>(s);
    switch (what) {
      case Quantity::Rnea:
        rnea<double, N>(core->md, core->dd, bd, q, qd, qdd, s.tip_wrench);
        e.add(relative_error(core->dd.tau, kdl.inverse_dynamics(s)));
        break;
      case Quantity::MassMatrix:
        mass_matrix<double, N>(core->md, core->dd, q);
        e.add(relative_error(core->dd.M, kdl.mass_matrix(s.q)));
        break;
      case Quantity::Bias: {
        BaseMotion<double> b0 = bd;
        b0.twist_dot.setZero();
        bias_torque<double, N>(core->md, core->dd, b0, q, qd);
        const Eigen::VectorXd c_g =
            kdl.coriolis(s.q, s.qd) + kdl.gravity_torque(s.q, s.base_quaternion_wxyz, s.gravity);
        e.add(relative_error(core->dd.bias, c_g));
        break;
      }
      case Quantity::Gravity:
        gravity_torque<double, N>(core->md, core->dd, bd.pose.R, q);
        e.add(relative_error(core->dd.gravity, kdl.gravity_torque(s.q, s.base_quaternion_wxyz, s.gravity)));
        break;
    }
  }
  const char* names[] = {"rnea tau vs KDL", "mass matrix vs KDL", "bias c+g vs KDL", "gravity vs KDL"};
  report(mc.name, names[static_cast<int>(what)], e.value, kDouble);
}

const ModelCase& gimbal3() { return kModels[0]; }
const ModelCase& nonorth3() { return kModels[1]; }
const ModelCase& arm6() { return kModels[2]; }

TEST(RneaVsMujoco, Gimbal3MovingBase1000States) { vs_mujoco<3>(gimbal3(), Quantity::Rnea, 101); }
TEST(RneaVsMujoco, Nonorthogonal3MovingBase1000States) { vs_mujoco<3>(nonorth3(), Quantity::Rnea, 102); }
TEST(RneaVsMujoco, Arm6MovingBase1000States) { vs_mujoco<6>(arm6(), Quantity::Rnea, 103); }
TEST(MassMatrixVsMujoco, Gimbal3_1000States) { vs_mujoco<3>(gimbal3(), Quantity::MassMatrix, 111); }
TEST(MassMatrixVsMujoco, Nonorthogonal3_1000States) { vs_mujoco<3>(nonorth3(), Quantity::MassMatrix, 112); }
TEST(MassMatrixVsMujoco, Arm6_1000States) { vs_mujoco<6>(arm6(), Quantity::MassMatrix, 113); }
TEST(BiasVsMujoco, Gimbal3MovingBase1000States) { vs_mujoco<3>(gimbal3(), Quantity::Bias, 121); }
TEST(BiasVsMujoco, Nonorthogonal3MovingBase1000States) { vs_mujoco<3>(nonorth3(), Quantity::Bias, 122); }
TEST(BiasVsMujoco, Arm6MovingBase1000States) { vs_mujoco<6>(arm6(), Quantity::Bias, 123); }
TEST(GravityVsMujoco, Gimbal3_1000States) { vs_mujoco<3>(gimbal3(), Quantity::Gravity, 131); }
TEST(GravityVsMujoco, Nonorthogonal3_1000States) { vs_mujoco<3>(nonorth3(), Quantity::Gravity, 132); }
TEST(GravityVsMujoco, Arm6_1000States) { vs_mujoco<6>(arm6(), Quantity::Gravity, 133); }

TEST(RneaVsKdl, Gimbal3FixedBase1000States) { vs_kdl<3>(gimbal3(), Quantity::Rnea, 201); }
TEST(RneaVsKdl, Nonorthogonal3FixedBase1000States) { vs_kdl<3>(nonorth3(), Quantity::Rnea, 202); }
TEST(RneaVsKdl, Arm6FixedBase1000States) { vs_kdl<6>(arm6(), Quantity::Rnea, 203); }
TEST(MassMatrixVsKdl, Gimbal3_1000States) { vs_kdl<3>(gimbal3(), Quantity::MassMatrix, 211); }
TEST(MassMatrixVsKdl, Nonorthogonal3_1000States) { vs_kdl<3>(nonorth3(), Quantity::MassMatrix, 212); }
TEST(MassMatrixVsKdl, Arm6_1000States) { vs_kdl<6>(arm6(), Quantity::MassMatrix, 213); }
TEST(BiasVsKdl, Gimbal3FixedBase1000States) { vs_kdl<3>(gimbal3(), Quantity::Bias, 221); }
TEST(BiasVsKdl, Nonorthogonal3FixedBase1000States) { vs_kdl<3>(nonorth3(), Quantity::Bias, 222); }
TEST(BiasVsKdl, Arm6FixedBase1000States) { vs_kdl<6>(arm6(), Quantity::Bias, 223); }
TEST(GravityVsKdl, Gimbal3FixedBase1000States) { vs_kdl<3>(gimbal3(), Quantity::Gravity, 231); }
TEST(GravityVsKdl, Nonorthogonal3FixedBase1000States) { vs_kdl<3>(nonorth3(), Quantity::Gravity, 232); }
TEST(GravityVsKdl, Arm6FixedBase1000States) { vs_kdl<6>(arm6(), Quantity::Gravity, 233); }

}  // namespace
}  // namespace gimbal::oracle::test
