// Google Benchmark of the control loop (docs/performance.md): one whole tick (estimator,
// setpoint, pose law, dynamics, rate law, supervisor) for double and float on the 3-axis
// gimbal, open loop and on the closed loop's inputs, and the SIL (tick + plant, closed loop)
// per simulated millisecond.
#include "control/controller.hpp"
#include "control/loop.hpp"
#include "host/urdf_model.hpp"
#include "sim/plant/plant.hpp"

#include <benchmark/benchmark.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

namespace {

using namespace gimbal;

const Model<double, 3>& model() {
  static const Model<double, 3> m = host::load_urdf_file(GIMBAL_SOURCE_DIR "/sim/models/gimbal_yrp.urdf").model<3>();
  return m;
}

// A tick on synthetic inputs, open loop: an active, locked loop on a vibrating mount whose IMU
// does not see the torque, so it holds a standing error of about 12 deg (the joints sit at 0.1 and
// 0.2 rad, the camera level) and log() takes its far branch; a pan would end in a runaway fault
// after a second, and the figure with it. BM_TickClosedLoop below is the loop's working state.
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

// The plant at its defaults (RK4 at 8 kHz, the IMU at 1 kHz) with the loop closed through the
// HAL (control::ControlLoop), run untimed through the start-up (calibration, levelling and its
// probe) and 1 s more: the figures are the working state's, holding against the vibration.
template <typename S> struct ClosedLoop {
  const Model<S, 3> m = model().template cast<S>();
  sim::PlantSimulation<S, 3> plant;
  control::Controller<S, 3> ctl;
  control::ControlLoop<S, 3> loop;
  const char* error = nullptr;
  std::string message;

  static sim::PlantConfig<S, 3> plant_config(bool vibration) {
    sim::PlantConfig<S, 3> pc;
    if (vibration) {
      // Ramped in over 3.0 .. 3.5 s, after the gyro calibration at rest (as a scenario does).
      pc.base.vibration.angular_rms = Vec3<S>(S(0.02), S(0.02), S(0.01));
      pc.base.vibration.start_s = S(3);
      pc.base.vibration.ramp_s = S(0.5);
    }
    return pc;
  }
  explicit ClosedLoop(bool vibration)
      : plant(m, plant_config(vibration)), loop(ctl, plant.clock(), plant.imu(), plant.drives()) {
    plant.reset(VecN<S, 3>::Zero(), VecN<S, 3>::Zero());
    control::ControllerConfig<S, 3> cfg;
    cfg.estimator.calibration_s = S(1);  // the gimbal swings to rest first; calibrated by about 2.5 s
    error = ctl.configure(cfg, m);
    if (error) return;
    ctl.start();
    int settled = -1, level = 0;
    for (int k = 0; k < 30'000 && (k < 4000 || settled < 500 || level < 1000); ++k) {
      step();
      if (ctl.state() == hal::Lifecycle::active) ++settled;
      level = ctl.estimator().levelling() || !ctl.estimator().ready() ? 0 : level + 1;
    }
    if (ctl.state() != hal::Lifecycle::active) {
      message = std::string("the closed loop is not active after ") + std::to_string(double(plant.now_ns()) * 1e-9) +
                " s (state " + std::to_string(int(ctl.state())) + ", " + control::to_string(ctl.reason()) + ")";
      error = message.c_str();
    }
  }
  const control::Outputs<S, 3>& step() {
    const control::Outputs<S, 3>& out = loop.step();
    plant.advance(1'000'000);
    return out;
  }
};

// One simulated millisecond of the SIL, closed loop: one tick (active, locked, its torque to the
// motors), then the plant's 8 RK4 steps (8 kHz) with the IMU, encoder and motor models.
template <typename S> void BM_SilMillisecond(benchmark::State& state) {
  ClosedLoop<S> cl(state.range(0) != 0);
  if (cl.error) {
    state.SkipWithError(cl.error);
    return;
  }
  for (auto _ : state) benchmark::DoNotOptimize(cl.step().torque.data());
  if (cl.ctl.state() != hal::Lifecycle::active)
    state.SkipWithError((std::string("the loop left active (") + control::to_string(cl.ctl.reason()) + ")").c_str());
  state.counters["realtime_factor"] =
      benchmark::Counter(double(state.iterations()) * 1e-3, benchmark::Counter::kIsRate);
}

// The tick alone on the closed loop's inputs: 4,000 consecutive ticks of the vibrating SIL above
// are recorded with the controller's state at their start, then replayed against that state
// (the same inputs from the same state give the same ticks: the work is the closed loop's, with
// its sub-degree errors, not the open-loop BM_Tick's standing 12 deg); the controller is put back
// to the recorded state, untimed, every 4,000 ticks.
template <typename S> void BM_TickClosedLoop(benchmark::State& state) {
  constexpr int kRecorded = 4000;
  struct Record {
    control::Controller<S, 3> start;
    std::vector<control::Inputs<S, 3>> inputs;
    const char* error = nullptr;
  };
  static const Record rec = [] {
    Record r;
    ClosedLoop<S> cl(true);
    r.error = cl.error;
    if (r.error) return r;
    r.start = cl.ctl;
    for (int k = 0; k < kRecorded; ++k) {
      cl.step();
      r.inputs.push_back(cl.loop.inputs());
    }
    if (cl.ctl.state() != hal::Lifecycle::active) r.error = "the recorded loop left active";
    return r;
  }();
  if (rec.error) {
    state.SkipWithError(rec.error);
    return;
  }
  auto ctl = std::make_unique<control::Controller<S, 3>>(rec.start);
  std::size_t k = 0;
  for (auto _ : state) {
    if (k == rec.inputs.size()) {
      state.PauseTiming();
      *ctl = rec.start;
      k = 0;
      state.ResumeTiming();
    }
    benchmark::DoNotOptimize(ctl->tick(rec.inputs[k++]).torque.data());
  }
  if (ctl->state() != hal::Lifecycle::active) state.SkipWithError("the replayed loop left active");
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
BENCHMARK_TEMPLATE(BM_TickClosedLoop, double);
BENCHMARK_TEMPLATE(BM_TickClosedLoop, float);
BENCHMARK_TEMPLATE(BM_SilMillisecond, double)->Arg(0)->Arg(1);
BENCHMARK_TEMPLATE(BM_SilMillisecond, float)->Arg(1);
BENCHMARK_TEMPLATE(BM_ForwardDynamicsCall, double);
BENCHMARK_MAIN();
