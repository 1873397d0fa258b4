#include "core/dynamics.hpp"
#include "host/urdf_model.hpp"

#include <benchmark/benchmark.h>

#include <random>

namespace {
template <typename S> struct Fixture {
  gimbal::Model<S, 3> model;
  gimbal::Data<S, 3> data;
  gimbal::BaseMotion<S> base;
  gimbal::VecN<S, 3> q, qd, qdd, tau;
  Fixture() {
    model = gimbal::host::load_urdf_file(GIMBAL_SOURCE_DIR "/sim/models/gimbal_yrp.urdf").model<3>().template cast<S>();
    q << S(0.3), S(-0.4), S(0.7);
    qd << S(1.1), S(-0.3), S(0.5);
    qdd << S(2), S(1), S(-3);
    tau << S(0.1), S(0.2), S(-0.1);
    base.pose.R = gimbal::so3::exp<S>(gimbal::Vec3<S>(S(0.1), S(0.2), S(0.3)));
    base.twist << S(0.1), S(-0.2), S(0.3), S(1), S(2), S(-1);
    base.twist_dot << S(0.5), S(0.2), S(-0.3), S(0.1), S(3), S(-2);
  }
};
template <typename S> void BM_Rnea(benchmark::State& st) {
  Fixture<S> f;
  for (auto _ : st) {
    benchmark::DoNotOptimize(gimbal::rnea(f.model, f.data, f.base, f.q, f.qd, f.qdd));
    benchmark::ClobberMemory();
  }
}
template <typename S> void BM_MassMatrix(benchmark::State& st) {
  Fixture<S> f;
  for (auto _ : st) {
    benchmark::DoNotOptimize(gimbal::mass_matrix(f.model, f.data, f.q));
    benchmark::ClobberMemory();
  }
}
template <typename S> void BM_ForwardDynamics(benchmark::State& st) {
  Fixture<S> f;
  for (auto _ : st) {
    benchmark::DoNotOptimize(gimbal::forward_dynamics(f.model, f.data, f.base, f.q, f.qd, f.tau));
    benchmark::ClobberMemory();
  }
}
}  // namespace
BENCHMARK_TEMPLATE(BM_Rnea, double);
BENCHMARK_TEMPLATE(BM_Rnea, float);
BENCHMARK_TEMPLATE(BM_MassMatrix, double);
BENCHMARK_TEMPLATE(BM_MassMatrix, float);
BENCHMARK_TEMPLATE(BM_ForwardDynamics, double);
BENCHMARK_TEMPLATE(BM_ForwardDynamics, float);
BENCHMARK_MAIN();
