// The two oracles against each other, and MuJoCo's floating base against Newton's laws.
// Nothing here uses firmware/core: if these pass, MuJoCo and KDL (two unrelated
// implementations) agree, and the oracle conventions (free joint, base and tip wrenches)
// hold physically.
//
// Tolerances achieved on this machine (largest relative error over 1000 random states per
// model, |a - b| / |b|): see the numbers printed by each test; the asserted bounds are
// kAgree below.
#include "kdl_oracle.hpp"
#include "mujoco_oracle.hpp"
#include "test_support.hpp"

#include <mujoco/mujoco.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>

namespace gimbal::oracle::test {
namespace {

constexpr int kStates = 1000;
// MuJoCo vs KDL, relative to the norm of the quantity; measured max 4.8e-14 (c, gimbal_yrp),
// all others <= 1.5e-14.
constexpr double kAgree = 1e-12;

Eigen::Matrix4d world_pose(const State& s) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = s.base_rotation();
  T.topRightCorner<3, 1>() = s.base_position;
  return T;
}

struct MaxError {
  double value = 0;
  void add(double e) { value = std::max(value, e); }
};

// ---------------------------------------------------------------------------------------
// The URDF reaches MuJoCo unchanged.

TEST(MujocoImport, InertiaIsTheUrdfsAfterPreprocessing) {
  for (const auto& mc : kModels) {
    MujocoOracle mj(source_path(mc.path));
    const double raw = MujocoOracle::raw_import_inertia_error(source_path(mc.path));
    std::printf("%-15s MuJoCo inertia import error: preprocessed %.3g, MuJoCo's own fullinertia %.3g\n", mc.name,
                mj.import_inertia_error(), raw);
    EXPECT_LT(mj.import_inertia_error(), 1e-14) << mc.name;  // measured <= 1.2e-15
    EXPECT_EQ(mj.dof(), mc.dof) << mc.name;
  }
}

TEST(MujocoImport, SameChainAndDampingAsKdl) {
  for (const auto& mc : kModels) {
    MujocoOracle mj(source_path(mc.path));
    KdlOracle kdl(source_path(mc.path));
    EXPECT_EQ(mj.joint_names(), kdl.joint_names()) << mc.name;
    EXPECT_EQ(mj.base_link(), kdl.base_link()) << mc.name;
    EXPECT_EQ(mj.tool_link(), kdl.tool_link()) << mc.name;
    EXPECT_EQ(mj.damping(), kdl.damping()) << mc.name;
    EXPECT_GT(mj.damping().minCoeff(), 0.0) << mc.name << ": every model has damping on every joint";
  }
}

// ---------------------------------------------------------------------------------------
// MuJoCo 2.2.2 facts the oracle depends on, on a two-body MJCF model.

class MujocoFacts : public ::testing::Test {
 protected:
  void SetUp() override {
    const char* xml = R"(<mujoco><worldbody><body name="b"><freejoint/>
      <inertial pos="0.1 0.2 0.3" mass="2" diaginertia="0.1 0.2 0.3"/>
      <body name="c" pos="0.3 0 0"><joint name="h" type="hinge" axis="0 1 0" damping="0.7"/>
      <inertial pos="0.1 0 0" mass="1" diaginertia="0.01 0.02 0.03"/></body></body></worldbody></mujoco>)";
    auto vfs = std::make_unique<mjVFS>();
    mj_defaultVFS(vfs.get());
    const auto len = std::strlen(xml);
    ASSERT_EQ(mj_makeEmptyFileVFS(vfs.get(), "facts.xml", static_cast<int>(len)), 0);
    std::memcpy(vfs->filedata[mj_findFileVFS(vfs.get(), "facts.xml")], xml, len);
    char err[512] = "";
    m = mj_loadXML("facts.xml", vfs.get(), err, sizeof(err));
    mj_deleteVFS(vfs.get());
    ASSERT_NE(m, nullptr) << err;
    d = mj_makeData(m);
    const double qpos[] = {0.1, -0.2, 0.3, 0.9, 0.3, 0.1, -0.2, 0.4};
    mju_copy(d->qpos, qpos, 8);
    mju_normalize4(d->qpos + 3);
    for (int i = 0; i < m->nv; ++i) d->qvel[i] = 0.3 * i - 0.5;
  }
  void TearDown() override {
    mj_deleteData(d);
    mj_deleteModel(m);
  }
  Eigen::VectorXd inverse() {
    for (int i = 0; i < m->nv; ++i) d->qacc[i] = 0.2 * i - 0.4;
    mj_inverse(m, d);
    return Eigen::Map<Eigen::VectorXd>(d->qfrc_inverse, m->nv);
  }
  mjModel* m = nullptr;
  mjData* d = nullptr;
};

TEST_F(MujocoFacts, InverseIgnoresIntegratorAndXfrcApplied) {
  m->opt.integrator = mjINT_EULER;
  const Eigen::VectorXd euler = inverse();
  m->opt.integrator = mjINT_RK4;
  EXPECT_EQ(inverse(), euler);
  d->xfrc_applied[6 * 2 + 0] = 5;
  d->xfrc_applied[6 * 2 + 4] = 3;
  EXPECT_EQ(inverse(), euler) << "mj_inverse does not subtract J^T xfrc_applied";
}

TEST_F(MujocoFacts, InverseIsMassTimesQaccPlusBiasPlusDamping) {
  const Eigen::VectorXd with = inverse();
  m->opt.disableflags |= mjDSBL_PASSIVE;
  const Eigen::VectorXd without = inverse();
  m->opt.disableflags &= ~static_cast<int>(mjDSBL_PASSIVE);
  EXPECT_NEAR(with(6) - without(6), 0.7 * d->qvel[6], 1e-15) << "damping enters as +b qd";
  EXPECT_EQ((with - without).head<6>(), Eigen::VectorXd::Zero(6));
  EXPECT_EQ(m->dof_armature[6], 0.0);

  Eigen::VectorXd qacc(m->nv);
  for (int i = 0; i < m->nv; ++i) qacc(i) = 0.2 * i - 0.4;
  mj_forward(m, d);  // overwrites qacc
  EXPECT_NE(d->qacc[0], qacc(0)) << "mj_forward overwrites qacc";
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> M(m->nv, m->nv);
  mj_fullM(m, M.data(), d->qM);
  Eigen::VectorXd expect = M * qacc + Eigen::Map<Eigen::VectorXd>(d->qfrc_bias, m->nv);
  expect(6) += 0.7 * d->qvel[6];
  EXPECT_LT(relative_error(with, expect), 1e-14);
}

TEST_F(MujocoFacts, FreeJointVelocityAndForceFrames) {
  mju_zero(d->qvel, m->nv);
  d->qvel[4] = 1.0;  // angular dof 2 of the free joint
  mj_forward(m, d);
  mjtNum vel[6];
  mj_objectVelocity(m, d, mjOBJ_BODY, 1, vel, 0);
  const Eigen::Matrix3d R = Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(d->xmat + 9);
  // Body-frame angular velocity: the world angular velocity is R * e_y.
  EXPECT_LT((Eigen::Vector3d(vel[0], vel[1], vel[2]) - R.col(1)).norm(), 1e-15);
  // Linear qvel is the velocity of the body ORIGIN (the COM moves with omega x (com - origin)).
  const Eigen::Vector3d c = Eigen::Map<Eigen::Vector3d>(d->xipos + 3) - Eigen::Map<Eigen::Vector3d>(d->xpos + 3);
  EXPECT_LT((Eigen::Vector3d(vel[3], vel[4], vel[5]) - R.col(1).cross(c)).norm(), 1e-15);

  // Static: the free joint's force is the world force, its torque the body-frame torque
  // about the body origin. COMs in the free body's frame: (0.1, 0.2, 0.3) (mass 2) and
  // (0.3, 0, 0) + Ry(q) (0.1, 0, 0) (mass 1, hinge angle q = qpos[7]).
  mju_zero(d->qvel, m->nv);
  mju_zero(d->qacc, m->nv);
  mj_inverse(m, d);
  const double q = d->qpos[7];
  const Eigen::Vector3d c1(0.1, 0.2, 0.3), c2(0.3 + 0.1 * std::cos(q), 0, -0.1 * std::sin(q));
  const Eigen::Vector3d up(0, 0, 9.81);
  const Eigen::Vector3d torque_body = c1.cross(R.transpose() * (2 * up)) + c2.cross(R.transpose() * up);
  EXPECT_LT((Eigen::Map<Eigen::Vector3d>(d->qfrc_inverse) - 3 * up).norm(), 1e-13);
  EXPECT_LT((Eigen::Map<Eigen::Vector3d>(d->qfrc_inverse + 3) - torque_body).norm(), 1e-13);
}

// ---------------------------------------------------------------------------------------
// MuJoCo vs KDL, fixed base with an arbitrary orientation, 1000 random states per model.

void oracles_agree(const ModelCase& mc, std::uint64_t seed) {
  MujocoOracle mj(source_path(mc.path));
  KdlOracle kdl(source_path(mc.path));
  ASSERT_EQ(mj.dof(), mc.dof);
  ASSERT_EQ(kdl.dof(), mc.dof);
  Random r(seed);
  MaxError tau, M, c, g, fk, tau_lin;
  for (int k = 0; k < kStates; ++k) {
    const State s = random_fixed_base_state(r, mc.dof);
    tau.add(relative_error(mj.inverse_dynamics(s), kdl.inverse_dynamics(s)));
    M.add(relative_error(mj.mass_matrix(s.q), kdl.mass_matrix(s.q)));
    const Eigen::VectorXd g_mj = mj.gravity_torque(s.q, s.base_quaternion_wxyz, s.gravity);
    g.add(relative_error(g_mj, kdl.gravity_torque(s.q, s.base_quaternion_wxyz, s.gravity)));
    State sc = s;
    sc.gravity.setZero();
    c.add(relative_error(mj.bias(sc), kdl.coriolis(s.q, s.qd)));
    fk.add(relative_error(mj.tool_pose(s.q), kdl.tool_pose(s.q)));
    // A linearly accelerating base (no rotation): KDL folds it into gravity.
    State sa = s;
    sa.base_twist_dot.tail<3>() = r.uniform(3, -2, 2);
    tau_lin.add(relative_error(mj.inverse_dynamics(sa), kdl.inverse_dynamics(sa)));
  }
  std::printf("%-15s MuJoCo vs KDL, max relative error: tau %.2g  M %.2g  c %.2g  g %.2g  fk %.2g  "
              "tau(base accel) %.2g\n",
              mc.name, tau.value, M.value, c.value, g.value, fk.value, tau_lin.value);
  EXPECT_LT(tau.value, kAgree);
  EXPECT_LT(M.value, kAgree);
  EXPECT_LT(c.value, kAgree);
  EXPECT_LT(g.value, kAgree);
  EXPECT_LT(fk.value, kAgree);
  EXPECT_LT(tau_lin.value, kAgree);
}

TEST(MujocoVsKdl, Gimbal3FixedBase1000States) { oracles_agree(kModels[0], 11); }
TEST(MujocoVsKdl, Nonorthogonal3FixedBase1000States) { oracles_agree(kModels[1], 12); }
TEST(MujocoVsKdl, Arm6FixedBase1000States) { oracles_agree(kModels[2], 13); }

// Without the preprocessing MuJoCo diagonalises the full tensors itself; this measures how
// far that alone moves it from KDL (the reason for the preprocessing).
TEST(MujocoVsKdl, Nonorthogonal3WithMujocosOwnFullInertia) {
  const ModelCase& mc = kModels[1];
  MujocoOracle raw(source_path(mc.path), "", false);
  KdlOracle kdl(source_path(mc.path));
  Random r(14);
  MaxError tau, M;
  for (int k = 0; k < kStates; ++k) {
    const State s = random_fixed_base_state(r, mc.dof);
    tau.add(relative_error(raw.inverse_dynamics(s), kdl.inverse_dynamics(s)));
    M.add(relative_error(raw.mass_matrix(s.q), kdl.mass_matrix(s.q)));
  }
  std::printf("nonorthogonal3  MuJoCo (own fullinertia) vs KDL: tau %.2g  M %.2g\n", tau.value, M.value);
  EXPECT_LT(tau.value, 1e-6);
  EXPECT_LT(M.value, 1e-6);
}

TEST(MujocoVsKdl, DampingEntersAsViscousTorque) {
  for (const auto& mc : kModels) {
    MujocoOracle mj(source_path(mc.path));
    Random r(15);
    for (int k = 0; k < 50; ++k) {
      const State s = random_moving_base_state(r, mc.dof);
      const Eigen::VectorXd diff = mj.inverse_dynamics(s) - mj.inverse_dynamics_no_damping(s);
      EXPECT_LT((diff - mj.damping().cwiseProduct(s.qd)).norm(), 1e-13) << mc.name;
    }
  }
}

// ---------------------------------------------------------------------------------------
// MuJoCo's free base against Newton's laws for the whole system.

// At rest the vehicle carries the weight: base wrench force = -m_total g (in {0}) and the
// moment about the origin of {0} = (COM - origin) x force; with a tip wrench, the vehicle
// also balances it.
TEST(MujocoFreeBase, StaticBaseWrenchCarriesTheWeight) {
  for (const auto& mc : kModels) {
    MujocoOracle mj(source_path(mc.path));
    Random r(21);
    for (int k = 0; k < 100; ++k) {
      State s = State::at_rest(mc.dof);
      s.q = r.uniform(mc.dof, -M_PI, M_PI);
      s.base_quaternion_wxyz = r.quaternion();
      s.base_position = Eigen::Vector3d(r.uniform(-1, 1), r.uniform(-1, 1), r.uniform(-1, 1));
      const Eigen::Matrix3d R = s.base_rotation();
      Vector6d F0;
      mj.inverse_dynamics(s, &F0);
      const double mt = mj.total_mass();
      const Eigen::Vector3d f_world = -mt * s.gravity;
      EXPECT_LT((R * F0.tail<3>() - f_world).norm(), 1e-12 * mt * 9.81) << mc.name;
      // moment about the base origin = total mass * (COM - origin) x (-g)
      const Eigen::Vector3d c = mj.center_of_mass_world(s) - s.base_position;
      EXPECT_LT((R * F0.head<3>() - c.cross(f_world)).norm(), 1e-12 * mt * 9.81) << mc.name;

      // With a tip wrench the vehicle balances it as well (the actuators hold the pose).
      s.tip_wrench = r.uniform6(-2, 2);
      Vector6d F1;
      mj.inverse_dynamics(s, &F1);
      const Eigen::Matrix4d Tt = world_pose(s) * mj.tool_pose(s.q);
      const Eigen::Matrix3d Rtool = Tt.topLeftCorner<3, 3>();
      const Eigen::Vector3d ft = Rtool * s.tip_wrench.tail<3>();
      const Eigen::Vector3d mt_about_base =
          Rtool * s.tip_wrench.head<3>() + (Tt.topRightCorner<3, 1>() - s.base_position).cross(ft);
      EXPECT_LT((R * F1.tail<3>() - (f_world - ft)).norm(), 1e-12 * mt * 9.81) << mc.name;
      EXPECT_LT((R * F1.head<3>() - (c.cross(f_world) - mt_about_base)).norm(), 1e-12 * mt * 9.81) << mc.name;
    }
  }
}

// d/dt (momentum) = base wrench + gravity + tip wrench (all in the world, moments about the
// world origin), with the momentum's derivative from central differences along a trajectory
// that has the state's velocities and accelerations at t = 0.
TEST(MujocoFreeBase, NewtonEulerForTheWholeSystem) {
  for (const auto& mc : kModels) {
    MujocoOracle mj(source_path(mc.path));
    Random r(22);
    MaxError err;
    for (int k = 0; k < 50; ++k) {
      const State s = random_moving_base_state(r, mc.dof);
      const Eigen::Matrix3d R = s.base_rotation();
      const Eigen::Vector3d w = s.base_twist.head<3>(), v = s.base_twist.tail<3>();
      const Eigen::Vector3d wd = s.base_twist_dot.head<3>(), vd = s.base_twist_dot.tail<3>();
      const Eigen::Vector3d u0 = R * v, a0 = R * (vd + w.cross(v));  // world velocity/accel of the origin
      auto at = [&](double t) {
        State st = s;
        st.q = s.q + s.qd * t + 0.5 * t * t * s.qdd;
        st.qd = s.qd + s.qdd * t;
        const Eigen::Vector3d phi = w * t + 0.5 * t * t * wd;
        const Eigen::Matrix3d Rt = R * Eigen::AngleAxisd(phi.norm(), phi.normalized()).toRotationMatrix();
        const Eigen::Quaterniond qt(Rt);
        st.base_quaternion_wxyz = Eigen::Vector4d(qt.w(), qt.x(), qt.y(), qt.z());
        st.base_position = s.base_position + u0 * t + 0.5 * t * t * a0;
        st.base_twist.head<3>() = w + wd * t;
        st.base_twist.tail<3>() = Rt.transpose() * (u0 + a0 * t);
        return mj.momentum(st);
      };
      // Central differences with one Richardson step (error O(h^4)).
      const double h = 1e-3;
      const Vector6d d1 = (at(h) - at(-h)) / (2 * h), d2 = (at(h / 2) - at(-h / 2)) / h;
      const Vector6d dH = (4 * d2 - d1) / 3;

      Vector6d F0;
      mj.inverse_dynamics(s, &F0);
      Vector6d W = mj.gravity_wrench_world(s);
      const Eigen::Vector3d fb = R * F0.tail<3>();
      W.head<3>() += R * F0.head<3>() + s.base_position.cross(fb);
      W.tail<3>() += fb;
      const Eigen::Matrix4d Tt = world_pose(s) * mj.tool_pose(s.q);
      const Eigen::Matrix3d Rtool = Tt.topLeftCorner<3, 3>();
      const Eigen::Vector3d ft = Rtool * s.tip_wrench.tail<3>();
      W.head<3>() += Rtool * s.tip_wrench.head<3>() + Tt.topRightCorner<3, 1>().cross(ft);
      W.tail<3>() += ft;
      err.add(relative_error(W, dH));
    }
    std::printf("%-15s free base: d/dt momentum vs external wrench, max relative error %.2g\n", mc.name,
                err.value);
    EXPECT_LT(err.value, 1e-8) << mc.name;
  }
}

}  // namespace
}  // namespace gimbal::oracle::test
