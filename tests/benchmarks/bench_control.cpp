// Google Benchmark of the control loop (docs/performance.md): one whole tick (estimator,
// setpoint, pose law, dynamics, rate law, supervisor) for double and float on the 3-axis
// gimbal, and the SIL (tick + plant) per simulated millisecond.
#include "control/controller.hpp"
#include "host/urdf_model.hpp"
#include "sim/plant/plant.hpp"

#include <benchmark/benchmark.h>

#include <cmath>
#include <string>

namespace {

using namespace gimbal;

const Model<double, 3>& model() {
  static const Model<double, 3> m = host::load_urdf_file(GIMBAL_SOURCE_DIR "/sim/models/gimbal_yrp.urdf").model<3>();
  return m;
}

// A tick on realistic inputs: an active, locked loop on a vibrating mount (the IMU does not see
// the torque: a pan would end in a runaway fault after a second, and the figure with it).
template <typename S> void BM_Tick(benchmark::State& state) {
  control::Controller<S, 3> ctl;
  control::ControllerConfig<S, 3> cfg;
  cfg.estimator.calibration_s = S(0.01);
  ctl.configure(cfg, model().template cast<S>());
  ctl.start();
  control::Inputs<S, 3> in;
  std::int64_t t = 0;
  auto fill = [&](int k) {
    t += 1'000'000;
    in.now_ns = t;
    in.imu.valid = true;
    in.imu.timestamp_ns = t;
    const S v = S(0.01) * S(std::sin(0.37 * k));
    in.imu.gyro = Vec3<S>(v, S(-0.5) * v, S(0.2) * v);
    in.imu.accel = Vec3<S>(S(0.1) * v, S(0.05), S(9.81));
    in.imu_new = true;
    for (int i = 0; i < 3; ++i) {
      auto& j = in.joints[std::size_t(i)];
      j.position = S(0.1) * S(i) + v;
      j.velocity = S(2) * v;
      j.temperature = S(40);
      j.timestamp_ns = t;
      j.valid = true;
    }
  };
  int k = 0;
  for (; k < 100; ++k) {  // calibrate and activate
    fill(k);
    ctl.tick(in);
  }
  for (auto _ : state) {
    fill(++k);
    const auto& out = ctl.tick(in);
    benchmark::DoNotOptimize(out.torque.data());
  }
  if (ctl.state() != hal::Lifecycle::active)
    state.SkipWithError((std::string("the loop is not active (") + control::to_string(ctl.reason()) + "): the figure would be a fault path").c_str());
}

// One simulated millisecond of the SIL: one tick plus the plant's 8 RK4 steps (8 kHz).
template <typename S> void BM_SilMillisecond(benchmark::State& state) {
  sim::PlantConfig<S, 3> pc;
  if (state.range(0)) pc.base.vibration.angular_rms = Vec3<S>(S(0.02), S(0.02), S(0.01));
  const Model<S, 3> m = model().template cast<S>();
  sim::PlantSimulation<S, 3> plant(m, pc);
  plant.reset(VecN<S, 3>::Zero(), VecN<S, 3>::Zero());
  plant.drives().enable();
  const VecN<S, 3> tau(S(0.01), S(-0.02), S(0.015));
  control::Controller<S, 3> ctl;
  control::ControllerConfig<S, 3> cfg;
  ctl.configure(cfg, m);
  control::Inputs<S, 3> in;
  for (auto _ : state) {
    in.now_ns = plant.now_ns();
    in.imu_new = plant.imu().read(in.imu);
    plant.drives().read(in.joints);
    benchmark::DoNotOptimize(ctl.tick(in).torque.data());
    plant.drives().command_torque(tau);
    plant.advance(1'000'000);
  }
  state.counters["realtime_factor"] =
      benchmark::Counter(double(state.iterations()) * 1e-3, benchmark::Counter::kIsRate);
}

// The plant alone: one RK4 step of the 3-axis gimbal's forward dynamics (4 evaluations).
template <typename S> void BM_ForwardDynamicsCall(benchmark::State& state) {
  const Model<S, 3> m = model().template cast<S>();
  Data<S, 3> d;
  BaseMotion<S> b;
  b.twist << S(0.1), S(-0.2), S(0.05), S(0), S(0), S(0);
  VecN<S, 3> q(S(0.1), S(0.2), S(-0.3)), qd(S(0.5), S(-0.2), S(0.1)), tau(S(0.01), S(0.02), S(-0.01));
  for (auto _ : state) {
    benchmark::DoNotOptimize(forward_dynamics<S, 3>(m, d, b, q, qd, tau).data());
    q(0) += S(1e-7);
  }
}

}  // namespace

BENCHMARK_TEMPLATE(BM_Tick, double);
BENCHMARK_TEMPLATE(BM_Tick, float);
BENCHMARK_TEMPLATE(BM_SilMillisecond, double)->Arg(0)->Arg(1);
BENCHMARK_TEMPLATE(BM_SilMillisecond, float)->Arg(1);
BENCHMARK_TEMPLATE(BM_ForwardDynamicsCall, double);
BENCHMARK_MAIN();
