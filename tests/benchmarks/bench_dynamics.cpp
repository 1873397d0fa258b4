// This core against Orocos KDL and MuJoCo on the same 3-joint gimbal model, in one run.
// Ratios, not absolute times, are what docs/performance.md records: these machines are noisy.
//
//   BM_Rnea<S>            gimbal::rnea, moving base (twist and its derivative nonzero)
//   BM_KdlRne             KDL ChainIdSolver_RNE::CartToJnt (fixed base: KDL has no moving base)
//   BM_MujocoInverse      mj_inverse with a free joint on the base (moving base)
//   BM_MassMatrix<S>      gimbal::mass_matrix
//   BM_KdlJntToMass       KDL ChainDynParam::JntToMass
//   BM_MujocoMass         mj_kinematics + mj_comPos + mj_crb (what MuJoCo needs for qM)
//   BM_ForwardDynamics<S> gimbal::forward_dynamics (RNEA bias + M + Cholesky), moving base
//   BM_MujocoForward      mj_forward, constraint solver disabled
#include "core/dynamics.hpp"
#include "host/urdf_model.hpp"

#include <benchmark/benchmark.h>

#ifdef GIMBAL_BENCH_ORACLES
#include "kdl_oracle.hpp"
#include "mujoco_oracle.hpp"

#include <kdl/chain.hpp>
#include <kdl/chaindynparam.hpp>
#include <kdl/chainidsolver_recursive_newton_euler.hpp>
#include <mujoco/mujoco.h>
#endif

namespace {

const char* const kModel = GIMBAL_SOURCE_DIR "/sim/models/gimbal_yrp.urdf";

// One fixed, generic state: all joints away from zero, a moving and accelerating base.
struct BenchState {
  double q[3] = {0.3, -0.4, 0.7}, qd[3] = {1.1, -0.3, 0.5}, qdd[3] = {2.0, 1.0, -3.0};
  double tau[3] = {0.1, 0.2, -0.1};
  double twist[6] = {0.1, -0.2, 0.3, 1.0, 2.0, -1.0};
  double twist_dot[6] = {0.5, 0.2, -0.3, 0.1, 3.0, -2.0};
  double rot[3] = {0.1, 0.2, 0.3};  // base attitude, rotation vector
};

template <typename S> struct Core {
  gimbal::Model<S, 3> model;
  gimbal::Data<S, 3> data;
  gimbal::BaseMotion<S> base;
  gimbal::VecN<S, 3> q, qd, qdd, tau;
  Core() {
    model = gimbal::host::load_urdf_file(kModel).model<3>().template cast<S>();
    const BenchState b;
    for (int i = 0; i < 3; ++i) {
      q(i) = S(b.q[i]);
      qd(i) = S(b.qd[i]);
      qdd(i) = S(b.qdd[i]);
      tau(i) = S(b.tau[i]);
    }
    for (int i = 0; i < 6; ++i) {
      base.twist(i) = S(b.twist[i]);
      base.twist_dot(i) = S(b.twist_dot[i]);
    }
    base.pose.R = gimbal::so3::exp<S>(gimbal::Vec3<S>(S(b.rot[0]), S(b.rot[1]), S(b.rot[2])));
  }
};

template <typename S> void BM_Rnea(benchmark::State& st) {
  Core<S> c;
  for (auto _ : st) {
    benchmark::DoNotOptimize(gimbal::rnea(c.model, c.data, c.base, c.q, c.qd, c.qdd).data());
    benchmark::ClobberMemory();
  }
}
template <typename S> void BM_MassMatrix(benchmark::State& st) {
  Core<S> c;
  for (auto _ : st) {
    benchmark::DoNotOptimize(gimbal::mass_matrix(c.model, c.data, c.q).data());
    benchmark::ClobberMemory();
  }
}
template <typename S> void BM_ForwardDynamics(benchmark::State& st) {
  Core<S> c;
  for (auto _ : st) {
    benchmark::DoNotOptimize(gimbal::forward_dynamics(c.model, c.data, c.base, c.q, c.qd, c.tau).data());
    benchmark::ClobberMemory();
  }
}

#ifdef GIMBAL_BENCH_ORACLES
void BM_KdlRne(benchmark::State& st) {
  gimbal::oracle::KdlOracle kdl(kModel);
  const KDL::Chain& chain = kdl.chain();
  KDL::ChainIdSolver_RNE solver(chain, KDL::Vector(0, 0, -9.81));
  const BenchState b;
  KDL::JntArray q(3), qd(3), qdd(3), tau(3);
  for (unsigned i = 0; i < 3; ++i) {
    q(i) = b.q[i];
    qd(i) = b.qd[i];
    qdd(i) = b.qdd[i];
  }
  KDL::Wrenches f(chain.getNrOfSegments());
  for (auto _ : st) {
    benchmark::DoNotOptimize(solver.CartToJnt(q, qd, qdd, f, tau));
    benchmark::DoNotOptimize(tau.data.data());
    benchmark::ClobberMemory();
  }
}
void BM_KdlJntToMass(benchmark::State& st) {
  gimbal::oracle::KdlOracle kdl(kModel);
  KDL::ChainDynParam dyn(kdl.chain(), KDL::Vector(0, 0, -9.81));
  const BenchState b;
  KDL::JntArray q(3);
  for (unsigned i = 0; i < 3; ++i) q(i) = b.q[i];
  KDL::JntSpaceInertiaMatrix M(3);
  for (auto _ : st) {
    benchmark::DoNotOptimize(dyn.JntToMass(q, M));
    benchmark::DoNotOptimize(M.data.data());
    benchmark::ClobberMemory();
  }
}

// The oracle sets qpos, qvel and qacc (free base included) once; the loop times MuJoCo alone.
struct Mujoco {
  gimbal::oracle::MujocoOracle oracle{kModel};
  mjModel* m = oracle.mj_model();
  mjData* d = oracle.mj_data();
  Mujoco() {
    const BenchState b;
    gimbal::oracle::State s;
    s.q = Eigen::Map<const Eigen::Vector3d>(b.q);
    s.qd = Eigen::Map<const Eigen::Vector3d>(b.qd);
    s.qdd = Eigen::Map<const Eigen::Vector3d>(b.qdd);
    s.base_position.setZero();
    const Eigen::AngleAxisd aa(Eigen::Vector3d(b.rot[0], b.rot[1], b.rot[2]).norm(),
                               Eigen::Vector3d(b.rot[0], b.rot[1], b.rot[2]).normalized());
    const Eigen::Quaterniond qb(aa);
    s.base_quaternion_wxyz << qb.w(), qb.x(), qb.y(), qb.z();
    s.base_twist = Eigen::Map<const gimbal::oracle::Vector6d>(b.twist);
    s.base_twist_dot = Eigen::Map<const gimbal::oracle::Vector6d>(b.twist_dot);
    (void)oracle.inverse_dynamics_no_damping(s);  // leaves qpos, qvel, qacc in d
    for (int i = 0; i < 3; ++i) d->qfrc_applied[oracle.dof_addresses()[static_cast<size_t>(i)]] = b.tau[i];
  }
};
void BM_MujocoInverse(benchmark::State& st) {
  Mujoco mj;
  for (auto _ : st) {
    mj_inverse(mj.m, mj.d);
    benchmark::DoNotOptimize(mj.d->qfrc_inverse);
    benchmark::ClobberMemory();
  }
}
void BM_MujocoMass(benchmark::State& st) {
  Mujoco mj;
  for (auto _ : st) {
    mj_kinematics(mj.m, mj.d);
    mj_comPos(mj.m, mj.d);
    mj_crb(mj.m, mj.d);
    benchmark::DoNotOptimize(mj.d->qM);
    benchmark::ClobberMemory();
  }
}
void BM_MujocoForward(benchmark::State& st) {
  Mujoco mj;
  for (auto _ : st) {
    mj_forward(mj.m, mj.d);
    benchmark::DoNotOptimize(mj.d->qacc);
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_KdlRne);
BENCHMARK(BM_MujocoInverse);
BENCHMARK(BM_KdlJntToMass);
BENCHMARK(BM_MujocoMass);
BENCHMARK(BM_MujocoForward);
#endif

}  // namespace

BENCHMARK_TEMPLATE(BM_Rnea, double);
BENCHMARK_TEMPLATE(BM_Rnea, float);
BENCHMARK_TEMPLATE(BM_MassMatrix, double);
BENCHMARK_TEMPLATE(BM_MassMatrix, float);
BENCHMARK_TEMPLATE(BM_ForwardDynamics, double);
BENCHMARK_TEMPLATE(BM_ForwardDynamics, float);

BENCHMARK_MAIN();
