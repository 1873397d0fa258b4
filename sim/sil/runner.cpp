// The SIL runner (runner.hpp). One control tick: loop.step() at plant time t (the HAL reads the
// sensors as of t), then the plant advances one control period with the torque held.
#include "runner.hpp"

#include "plant_setup.hpp"

#include "control/loop.hpp"
#include "drives/can_backend.hpp"
#include "hal/loopback_bus.hpp"
#include "sim/emulated/gimbal.hpp"
#include "host/urdf_model.hpp"
#include "sim/plant/perturb.hpp"
#include "sim/plant/plant.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <ostream>
#include <sstream>

namespace gimbal::sil {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

}  // namespace

Stats stats_of(std::vector<double>& v) {
  Stats s;
  if (v.empty()) return s;
  double sq = 0;
  for (double x : v) {
    sq += x * x;
    s.max = std::max(s.max, x);
  }
  s.rms = std::sqrt(sq / double(v.size()));
  const std::size_t k = std::min(v.size() - 1, std::size_t(std::ceil(0.99 * double(v.size()))) - 1);
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(k), v.end());
  s.p99 = v[k];
  return s;
}

namespace {

control::Mode mode_of(const std::string& m) {
  if (m == "follow") return control::Mode::follow;
  if (m == "fpv") return control::Mode::fpv;
  if (m == "rate") return control::Mode::rate;
  if (m == "angle") return control::Mode::angle;
  if (m == "recenter") return control::Mode::recenter;
  return control::Mode::lock;
}

// Vehicle-style roll, pitch, yaw [deg] -> rotation Rz Ry Rx: an interface convenience of the
// scenario file only; nothing inside the loop sees angles.
Mat3<double> from_rpy_deg(const std::array<double, 3>& a) {
  return (Eigen::AngleAxisd(a[2] * kDeg, Vec3<double>::UnitZ()) * Eigen::AngleAxisd(a[1] * kDeg, Vec3<double>::UnitY()) *
          Eigen::AngleAxisd(a[0] * kDeg, Vec3<double>::UnitX()))
      .toRotationMatrix();
}

// The rest pose of the unpowered gimbal: a local minimum, from q_init, of its potential energy
// V(q) (gravity, plus the end stops' springs k over^2 / 2 past a limit) by damped Newton: the
// gradient is g(q) plus the stops' forces, the Hessian its central difference (N x N: the joints
// of an unbalanced chain are coupled, and a per-joint step stalls on them), shifted until
// positive definite so that every step goes downhill, with a backtracking line search on V.
// Then settled by simulating the unpowered plant (end stops, friction) so the run starts truly
// still: the gyro is calibrated on a still gimbal, as on the bench.
template <int N>
VecN<double, N> rest_pose(const Model<double, N>& m, const Mat3<double>& R0, VecN<double, N> q, double stop_stiffness) {
  using Vec = VecN<double, N>;
  Data<double, N> d;
  const Vec3<double> gw = R0.transpose() * m.gravity;  // gravity in the base frame
  const auto over = [&](const Vec& x, int i) {
    return x(i) > m.upper(i) ? x(i) - m.upper(i) : (x(i) < m.lower(i) ? x(i) - m.lower(i) : 0.0);
  };
  const auto potential = [&](const Vec& x) {
    forward_kinematics<double, N>(m, d, x);
    double v = 0;
    for (int i = 0; i < N; ++i) {
      const auto k = std::size_t(i);
      const Vec3<double> com = d.link[k].act(Vec3<double>(m.joint_first_moment.col(i) / m.mass(i)));
      v -= m.mass(i) * gw.dot(com);
      v += 0.5 * stop_stiffness * over(x, i) * over(x, i);
    }
    return v;
  };
  const auto gradient = [&](const Vec& x) {
    Vec g = gravity_torque<double, N>(m, d, R0, x);
    for (int i = 0; i < N; ++i) g(i) += stop_stiffness * over(x, i);
    return g;
  };
  for (int it = 0; it < 200; ++it) {
    const Vec g = gradient(q);
    if (!(g.norm() > 1e-13)) break;
    Eigen::Matrix<double, N, N> H;
    for (int j = 0; j < N; ++j) {
      Vec qp = q, qm = q;
      qp(j) += 1e-6;
      qm(j) -= 1e-6;
      H.col(j) = (gradient(qp) - gradient(qm)) / 2e-6;
    }
    H = (0.5 * (H + H.transpose())).eval();
    Vec step = -g;
    for (double shift = 0; shift < 1e6; shift = shift > 0 ? 10 * shift : 1e-6 * (1 + H.diagonal().cwiseAbs().maxCoeff())) {
      const Eigen::LLT<Eigen::Matrix<double, N, N>> llt(H + shift * Eigen::Matrix<double, N, N>::Identity());
      if (llt.info() == Eigen::Success) {
        step = llt.solve(-g);
        break;
      }
    }
    const double longest = step.cwiseAbs().maxCoeff();
    if (longest > 0.3) step *= 0.3 / longest;
    const double v0 = potential(q);
    double a = 1;
    while (a > 1e-6 && !(potential(q + a * step) < v0 + 1e-4 * a * g.dot(step))) a *= 0.5;
    if (a <= 1e-6) break;  // no descent left at round-off: a minimum
    q += a * step;
  }
  return q;
}

// The autopilot: samples of the vehicle's true motion at its rate, delivered after its
// latency, with noise (seeded).
template <typename S, int N> class AutopilotSource final : public hal::VehicleSource<S> {
 public:
  AutopilotSource(const Scenario& sc, const sim::PlantSimulation<S, N>& plant, sim::Rng rng)
      : plant_(plant), rng_(rng), period_(1.0 / sc.autopilot_rate_hz), latency_(sc.autopilot_latency_ms * 1e-3),
        accel_noise_(sc.autopilot_acceleration_noise), rate_noise_(sc.autopilot_rate_noise_dps * kDeg),
        send_rate_(sc.autopilot_rate) {}
  bool read(hal::VehicleState<S>& out) override {
    const double t = plant_.now_s() - latency_;
    if (t < 0) return false;
    const auto k = std::int64_t(std::floor(t / period_));
    if (k <= last_) return false;
    last_ = k;
    const double ts = double(k) * period_;
    const auto b = plant_.base_generator().sample(ts);
    const auto b0 = plant_.base_generator().sample(ts - period_);
    out.quaternion_wxyz = so3::to_quaternion_wxyz<double>(b.motion.pose.R.template cast<double>()).template cast<S>();
    // An autopilot reports its filtered estimate, not the instantaneous rotor vibration: the
    // acceleration averaged over its sample period (exact, from the analytic velocity).
    Vec3<double> a = (b.velocity_world - b0.velocity_world).template cast<double>() / period_;
    Vec3<double> w = b.motion.twist.template head<3>().template cast<double>();
    for (int i = 0; i < 3; ++i) {
      a(i) += accel_noise_ * rng_.normal();
      w(i) += rate_noise_ * rng_.normal();
    }
    out.acceleration = a.template cast<S>();
    out.has_acceleration = true;
    out.rate = w.template cast<S>();
    out.has_rate = send_rate_;
    out.timestamp_ns = hal::TimeNs(std::llround(ts * 1e9));
    out.valid = true;
    return true;
  }

 private:
  const sim::PlantSimulation<S, N>& plant_;
  sim::Rng rng_;
  double period_, latency_, accel_noise_, rate_noise_;
  bool send_rate_;
  std::int64_t last_ = -1;
};

}  // namespace

template <typename S, int N> ScenarioPlant<S, N> make_scenario_plant(const Scenario& sc, const host::UrdfChain& chain) {
  for (const PerJoint* p : {&sc.torque_limit, &sc.motor_torque_limit, &sc.motor_bandwidth_hz, &sc.motor_viscous,
                            &sc.motor_coulomb, &sc.motor_cogging})
    if (p->values.size() != 1 && p->values.size() != std::size_t(N))
      throw ScenarioError(sc.file + ": a per-joint setting has " + std::to_string(p->values.size()) +
                          " values; the model has " + std::to_string(N) + " joints (give 1 or " + std::to_string(N) + ")");
  for (const FaultSpec& f : sc.faults)
    if (f.joint > N) throw ScenarioError(sc.file + ": fault.joint " + std::to_string(f.joint) + " but the model has " +
                                         std::to_string(N) + " joints");

  // Models: the controller's nominal one, and the plant's, perturbed (seeded).
  const Model<double, N> nominal = chain.model<N>();
  sim::Rng rng(sc.seed);
  sim::Rng mismatch_rng = rng.fork(100);
  sim::MismatchConfig<double> mc;
  mc.inertia_fraction = sc.mismatch_inertia;
  mc.mass_fraction = sc.mismatch_mass;
  mc.com_offset_m = sc.mismatch_com;
  const Model<double, N> plant_double = sim::perturb_model<double, N>(nominal, mc, mismatch_rng);

  // Plant configuration. Run time 0 is plant time `startup`.
  sim::PlantConfig<S, N> pc;
  pc.rate_hz = sc.plant_hz;
  pc.seed = rng.fork(200).next();
  pc.base.roll = S(sc.attitude_deg[0] * kDeg);
  pc.base.pitch = S(sc.attitude_deg[1] * kDeg);
  pc.base.yaw = S(sc.attitude_deg[2] * kDeg);
  for (int a = 0; a < 3; ++a) {
    pc.base.vibration.angular_rms(a) = S(sc.vibration_angular_rms_dps[std::size_t(a)] * kDeg);
    pc.base.vibration.linear_rms(a) = S(sc.vibration_linear_rms[std::size_t(a)]);
    pc.base.gust.angle_rms(a) = S(sc.gust_angle_rms_deg[std::size_t(a)] * kDeg);
    pc.base.gust.linear_rms(a) = S(sc.gust_linear_rms[std::size_t(a)]);
  }
  pc.base.vibration.low_hz = S(sc.vibration_band_hz[0]);
  pc.base.vibration.high_hz = S(sc.vibration_band_hz[1]);
  pc.base.vibration.tones = sc.vibration_tones;
  pc.base.gust.low_hz = S(sc.gust_band_hz[0]);
  pc.base.gust.high_hz = S(sc.gust_band_hz[1]);
  pc.base.vibration.start_s = pc.base.gust.start_s = S(sc.startup - sc.spinup);
  pc.base.vibration.ramp_s = pc.base.gust.ramp_s = S(sc.spinup);
  for (const ManeuverSpec& m : sc.maneuvers) {
    sim::Maneuver<S> x;
    x.kind = m.kind == "yaw_rate_step"  ? sim::ManeuverKind::yaw_rate_step
             : m.kind == "roll_swing"   ? sim::ManeuverKind::roll_swing
             : m.kind == "pitch_swing"  ? sim::ManeuverKind::pitch_swing
                                        : sim::ManeuverKind::linear_acceleration;
    const bool angular = x.kind != sim::ManeuverKind::linear_acceleration;
    x.amplitude = S(angular ? m.amplitude * kDeg : m.amplitude);
    x.frequency_hz = S(m.frequency_hz);
    x.start_s = S(sc.startup + m.start);
    x.duration_s = S(m.duration);
    x.ramp_s = S(m.ramp);
    x.direction = Vec3<S>(S(m.direction[0]), S(m.direction[1]), S(m.direction[2]));
    pc.base.add(x);
  }
  pc.imu.rate_hz = S(sc.imu_rate_hz);
  pc.imu.latency_s = S(sc.imu_latency_ms * 1e-3);
  pc.imu.gyro_noise_density = S(sc.gyro_noise_density_dps * kDeg);
  pc.imu.gyro_bias_sigma = S(sc.gyro_bias_sigma_dps * kDeg);
  pc.imu.gyro_bias_walk = S(sc.gyro_bias_walk_dps * kDeg);
  pc.imu.accel_noise_density = S(sc.accel_noise_density_ug * 1e-6 * 9.80665);
  pc.imu.accel_bias_sigma = S(sc.accel_bias_sigma);
  if (!sc.quantise) pc.imu.gyro_lsb = pc.imu.accel_lsb = S(0);
  pc.encoder.counts_per_rev = sc.counts_per_rev;
  pc.encoder.velocity = sc.encoder_velocity == "true" ? sim::EncoderVelocity::truth : sim::EncoderVelocity::difference;
  for (int i = 0; i < N; ++i) {
    auto& mo = pc.motor[std::size_t(i)];
    const double lim = sc.motor_torque_limit.at(std::size_t(i));
    mo.torque_limit = lim > 0 ? S(lim) : std::numeric_limits<S>::infinity();
    mo.bandwidth_hz = S(sc.motor_bandwidth_hz.at(std::size_t(i)));
    mo.viscous = S(sc.motor_viscous.at(std::size_t(i)));
    mo.coulomb = S(sc.motor_coulomb.at(std::size_t(i)));
    mo.cogging = S(sc.motor_cogging.at(std::size_t(i)));
    mo.cogging_cycles = sc.cogging_cycles;
  }
  for (const FaultSpec& f : sc.faults) {
    sim::FaultConfig fc;
    fc.kind = f.kind == "imu_stop" ? sim::FaultKind::imu_stop
              : f.kind == "joint_stop" ? sim::FaultKind::joint_stop
                                       : sim::FaultKind::motor_error;
    fc.joint = f.joint - 1;
    fc.start_s = sc.startup + f.start;
    fc.end_s = sc.startup + f.end;
    fc.code = f.code;
    pc.add_fault(fc);
  }
  const Model<S, N> plant_model = plant_double.template cast<S>();
  auto plant = std::make_unique<sim::PlantSimulation<S, N>>(plant_model, pc);
  VecN<double, N> q_init = VecN<double, N>::Zero();
  for (int i = 0; i < N && i < 3; ++i) q_init(i) = sc.initial_joints_deg[std::size_t(i)] * kDeg;
  const Mat3<double> R0 = plant->base_generator().at(0.0).pose.R.template cast<double>();
  VecN<double, N> q0 = rest_pose<N>(plant_double, R0, q_init, double(pc.hard_stop.stiffness));
  {
    // Settle: 2 s of the unpowered plant on a still base, from the rest pose.
    sim::PlantConfig<S, N> quiet = pc;
    quiet.base = sim::BaseMotionConfig<S>{};
    quiet.base.roll = pc.base.roll;
    quiet.base.pitch = pc.base.pitch;
    quiet.base.yaw = pc.base.yaw;
    quiet.faults = {};
    auto settle = std::make_unique<sim::PlantSimulation<S, N>>(plant_model, quiet);
    settle->reset(q0.template cast<S>(), VecN<S, N>::Zero());
    // It starts at the static equilibrium, so it is usually at rest within milliseconds: it ends
    // once every joint has stayed below 1e-9 rad/s for 50 ms (the rest of the 2 s would move
    // q by less than 1e-9 rad), which keeps the sanitised builds' runs short.
    int still_ms = 0;
    for (int k = 0; k < 2000 && still_ms < 50; ++k) {
      settle->advance(1'000'000);
      still_ms = settle->qd().cwiseAbs().maxCoeff() < S(1e-9) ? still_ms + 1 : 0;
    }
    q0 = settle->q().template cast<double>();
  }
  plant->reset(q0.template cast<S>(), VecN<S, N>::Zero());
  ScenarioPlant<S, N> out;
  out.nominal = nominal;
  out.config = pc;
  out.plant = std::move(plant);
  return out;
}

template ScenarioPlant<double, 3> make_scenario_plant<double, 3>(const Scenario&, const host::UrdfChain&);

template <typename S, int N> control::ControllerConfig<S, N> controller_config(const Scenario& sc, const std::string& law) {
  control::ControllerConfig<S, N> cc = host::to_controller_config<N, S>(sc, sc.control_hz);
  cc.rate_law = law == "pid_only" ? control::RateLaw::pid_only : control::RateLaw::computed_torque;  // --compare, --baseline
  return cc;
}

template control::ControllerConfig<double, 3> controller_config<double, 3>(const Scenario&, const std::string&);

namespace {

// The full-stack path: CanBackend on one loopback node, the emulated devices on the other,
// the plant behind them. Per tick: the backend takes what arrived, the loop steps, the backend
// sends; then the devices take the commands at t, the plant advances to t + reply delay (the
// MIT replies leave with the state then) and on to t + dt (RawIMU at the IMU's rate).
struct CanStack {
  using Net = hal::LoopbackNetwork<2, 1024>;
  CanStack(const CanRunOptions& o, sim::PlantSimulation<double, 3>& plant, hal::Clock& clock)
      : net(&clock), fw_node(net.attach(o.system.bus.fd)), emu_node(net.attach(o.system.bus.fd)),
        backend(*fw_node, clock, o.system), emu(o.system, plant, *emu_node, gimbal_options(o)),
        reply_ns(hal::TimeNs(std::llround(std::max(0.0, o.reply_delay_us) * 1e3))) {}

  static sim::emulated::GimbalOptions<double> gimbal_options(const CanRunOptions& o) {
    sim::emulated::GimbalOptions<double> g;
    if (o.system.imu.rate_hz > 0) g.imu.rate_hz = o.system.imu.rate_hz;
    return g;
  }
  void advance(hal::TimeNs t, hal::TimeNs dt) { emu.step_period(t, dt, reply_ns); }

  Net net;
  Net::Node* fw_node;
  Net::Node* emu_node;
  hal::drives::CanBackend<double, 3> backend;
  sim::emulated::EmulatedGimbal<double, 3> emu;
  hal::TimeNs reply_ns;
};

template <typename S, int N> RunResult run(const Scenario& sc, const host::UrdfChain& chain, const RunOptions& opt) {
  RunResult res;
  res.scenario = sc.name;
  res.model = sc.model;
  res.scalar = std::is_same_v<S, float> ? "float" : "double";
  res.joints = N;
  res.duration = sc.duration;
  const std::string law = opt.rate_law.value_or(sc.rate_law);
  res.rate_law = law;
  ScenarioPlant<S, N> built = make_scenario_plant<S, N>(sc, chain);
  const Model<double, N>& nominal = built.nominal;
  std::unique_ptr<sim::PlantSimulation<S, N>> plant = std::move(built.plant);
  res.plant_step_hz = 1e9 / double(plant->step_ns());
  const sim::Rng rng(sc.seed);

  // Controller.
  const control::ControllerConfig<S, N> cc = controller_config<S, N>(sc, law);
  auto ctl = std::make_unique<control::Controller<S, N>>();
  if (const char* err = ctl->configure(cc, nominal.template cast<S>()))
    throw ScenarioError(sc.file + ": controller: " + err);
  std::unique_ptr<AutopilotSource<S, N>> autopilot;
  if (sc.autopilot) autopilot = std::make_unique<AutopilotSource<S, N>>(sc, *plant, rng.fork(300));
  hal::ImuSource<S>* imu_source = &plant->imu();
  hal::JointDrives<S, N>* drives = &plant->drives();
  std::unique_ptr<CanStack> can;
  if constexpr (std::is_same_v<S, double> && N == 3) {
    if (opt.can) {
      can = std::make_unique<CanStack>(*opt.can, *plant, plant->clock());
      if (can->backend.config_error() != hal::drives::ConfigError::none)
        throw ScenarioError(opt.can->file + ": the CAN backend refuses this configuration");
      // A gimbal.toml without [imu] has its IMU off the bus (SPI / I2C on the board): the loop
      // then reads the plant's IMU directly, at the scenario's rate, as in the plain SIL.
      if (opt.can->system.imu.enabled) imu_source = &can->backend.imu();
      drives = &can->backend.drives();
    }
  }
  control::ControlLoop<S, N> loop(*ctl, plant->clock(), *imu_source, *drives, autopilot.get());
  ctl->start();
  const Mat3<double> H = ctl->home_orientation().template cast<double>();  // the camera frame's

  std::vector<CommandSpec> commands = sc.commands;
  std::stable_sort(commands.begin(), commands.end(), [](const CommandSpec& a, const CommandSpec& b) { return a.at < b.at; });
  std::size_t next_command = 0;

  const auto dt_ns = std::int64_t(std::llround(1e9 / sc.control_hz));
  const auto total = std::int64_t(std::llround((sc.startup + sc.duration) * sc.control_hz));
  const auto start_tick = std::int64_t(std::llround(sc.startup * sc.control_hz));

  std::vector<double> err, ex, ey, ez, est, ctl_err, hold;
  Mat3<double> R_hold = Mat3<double>::Identity();
  err.reserve(std::size_t(total - start_tick));
  std::vector<double> tau_sq(N, 0.0), tau_max(N, 0.0), tau_step_sq(N, 0.0), tau_prev(N, 0.0);
  std::size_t saturated = 0;
  Mat3<double> C = Mat3<double>::Identity();  // estimator world -> true world, set at activation
  bool aligned = false;
  hal::Lifecycle last_state = hal::Lifecycle::inactive;
  control::FaultReason last_reason = control::FaultReason::none;
  // Settling: per goal-bearing command, the last run time the tool was outside tolerance.
  struct Open {
    std::size_t index;
    double at;
    double last_outside;
  };
  std::optional<Open> open;
  const double tol = sc.settle_tolerance_deg * kDeg;

  if (opt.log != nullptr) {
    std::ostream& o = *opt.log;
    o << "t,state,mode,error_deg,error_x_deg,error_y_deg,error_z_deg,estimate_error_deg";
    for (int i = 0; i < N; ++i) o << ",tau" << i + 1;
    for (int i = 0; i < N; ++i) o << ",q" << i + 1 << "_deg";
    o << ",base_wx_dps,base_wy_dps,base_wz_dps,base_ax,base_ay,base_az,saturated\n";
  }
  const auto wall0 = std::chrono::steady_clock::now();
  const std::int64_t progress_every = std::max<std::int64_t>(1, total / 100);
  for (std::int64_t k = 0; k < total; ++k) {
    const double t_run = double(k - start_tick) / sc.control_hz;
    while (next_command < commands.size() && k >= start_tick && commands[next_command].at <= t_run + 1e-12) {
      const CommandSpec& c = commands[next_command];
      if (c.action == "clear_fault") {
        ctl->clear_fault();
      } else if (c.action == "start") {
        ctl->start();
      } else if (c.action == "stop") {
        ctl->stop();
      } else {
        control::Command<S> cmd;
        cmd.mode = mode_of(c.mode);
        cmd.pan_rate = S(c.pan_dps * kDeg);
        cmd.tilt_rate = S(c.tilt_dps * kDeg);
        cmd.roll_rate = S(c.roll_dps * kDeg);
        cmd.frame = c.frame == "vehicle" ? control::AngleFrame::vehicle : control::AngleFrame::world;
        cmd.follow_pitch = c.follow_pitch;
        cmd.after_recenter = mode_of(c.after);
        Mat3<double> Rg = Mat3<double>::Identity();
        if (c.quaternion_wxyz) {
          const auto& q = *c.quaternion_wxyz;
          Rg = Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
        } else if (c.attitude_deg) {
          Rg = from_rpy_deg(*c.attitude_deg);
        }
        // World-frame angles are given in the true world; the loop's world differs by C.
        if (c.frame == "world" && aligned) Rg = C.transpose() * Rg;
        cmd.quaternion_wxyz = so3::to_quaternion_wxyz<double>(Rg).template cast<S>();
        ctl->command(cmd);
        Settling s;
        s.at = c.at;
        s.command = c.mode;
        res.settling.push_back(s);
        const bool has_goal = c.mode == "angle" || c.mode == "recenter" || c.mode == "lock";
        open = has_goal ? std::optional<Open>(Open{res.settling.size() - 1, c.at, c.at}) : std::nullopt;
      }
      ++next_command;
    }
    const hal::TimeNs t_tick = plant->now_ns();
    if (can) can->backend.poll(t_tick);
    const control::Outputs<S, N>& out = loop.step();
    if (can) can->backend.send_commands(t_tick);
    if (out.state != last_state || out.reason != last_reason) {
      res.events.push_back({t_run, control::to_string(out.state), control::to_string(out.reason)});
      last_state = out.state;
      last_reason = out.reason;
    }
    const Mat3<double> Rt = plant->tool_pose_world().R.template cast<double>();
    if (out.state == hal::Lifecycle::active && !res.active_at) res.active_at = t_run;
    // The loop's world (its estimate's, yaw arbitrary without an autopilot) is tied to the true
    // world when scoring starts (or at the first activation after it): from then on every
    // deviation of the camera from what the loop wants counts, estimator drift included.
    if (out.state == hal::Lifecycle::active && !aligned && k + 1 >= start_tick) {
      C = Rt * out.tool_estimate.template cast<double>().transpose();
      aligned = true;
    }
    const Mat3<double> Rd = C * out.desired.template cast<double>();
    // In the camera frame's axes (roll x forward, pitch y left, yaw z up at home: Command).
    const Vec3<double> e = H * so3::log<double>(Mat3<double>(Rt.transpose() * Rd)) / kDeg;
    const double est_e = so3::log<double>(Mat3<double>(Rt.transpose() * C * out.tool_estimate.template cast<double>())).norm() / kDeg;
    if (k >= start_tick) {
      if (can) {
        if (k == start_tick) R_hold = Rt;
        hold.push_back(so3::log<double>(Mat3<double>(Rt.transpose() * R_hold)).norm() / kDeg);
      }
      ++res.scored_ticks;
      if (out.state != hal::Lifecycle::active) ++res.inactive_ticks;
      if (aligned) {
        err.push_back(e.norm());
        ex.push_back(std::abs(e.x()));
        ey.push_back(std::abs(e.y()));
        ez.push_back(std::abs(e.z()));
        est.push_back(est_e);
        ctl_err.push_back(double(out.pointing_error) / kDeg);
      }
      for (int i = 0; i < N; ++i) {
        const double t = double(out.torque(i));
        tau_sq[std::size_t(i)] += t * t;
        tau_max[std::size_t(i)] = std::max(tau_max[std::size_t(i)], std::abs(t));
        if (k > start_tick) tau_step_sq[std::size_t(i)] += (t - tau_prev[std::size_t(i)]) * (t - tau_prev[std::size_t(i)]);
        tau_prev[std::size_t(i)] = t;
      }
      saturated += out.saturated;
      if (open && aligned) {
        const Mat3<double> Rg = C * ctl->setpoint().goal().template cast<double>();
        if (so3::log<double>(Mat3<double>(Rt.transpose() * Rg)).norm() > tol) open->last_outside = t_run;
        const bool next_is_new = next_command < commands.size() && commands[next_command].at <= t_run + 1.0 / sc.control_hz;
        if (next_is_new || k == total - 1) {
          if (open->last_outside < t_run) res.settling[open->index].time = open->last_outside - open->at;
          open.reset();
        }
      }
    }
    if (opt.log != nullptr && k % opt.log_every == 0) {
      std::ostream& o = *opt.log;
      const BaseMotion<S>& b = plant->base();
      const Vec3<double> a = plant->base_generator().acceleration_world(plant->now_s()).template cast<double>();
      o << t_run << ',' << int(out.state) << ',' << int(out.mode) << ',' << e.norm() << ',' << e.x() << ',' << e.y()
        << ',' << e.z() << ',' << est_e;
      for (int i = 0; i < N; ++i) o << ',' << double(out.torque(i));
      for (int i = 0; i < N; ++i) o << ',' << double(plant->q()(i)) / kDeg;
      o << ',' << double(b.twist(0)) / kDeg << ',' << double(b.twist(1)) / kDeg << ',' << double(b.twist(2)) / kDeg << ','
        << a.x() << ',' << a.y() << ',' << a.z() << ',' << int(out.saturated) << '\n';
    }
    if (can) can->advance(t_tick, dt_ns);
    else plant->advance(dt_ns);
    if (opt.progress && k % progress_every == 0) opt.progress(double(k) / double(total));
  }
  res.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  res.realtime_factor = (sc.startup + sc.duration) / std::max(res.wall_seconds, 1e-9);
  res.error = stats_of(err);
  res.axis[0] = stats_of(ex);
  res.axis[1] = stats_of(ey);
  res.axis[2] = stats_of(ez);
  res.estimate_error = stats_of(est);
  res.control_error = stats_of(ctl_err);
  const double n = double(std::max<std::size_t>(res.scored_ticks, 1));
  for (int i = 0; i < N; ++i) {
    res.torque_rms.push_back(std::sqrt(tau_sq[std::size_t(i)] / n));
    res.torque_max.push_back(tau_max[std::size_t(i)]);
    // Steps between the scored ticks: one fewer than those.
    res.torque_step_rms.push_back(std::sqrt(tau_step_sq[std::size_t(i)] / double(std::max<std::size_t>(res.scored_ticks, 2) - 1)));
  }
  res.saturated_fraction = double(saturated) / n;
  res.final_state = control::to_string(ctl->state());
  res.final_reason = control::to_string(ctl->reason());
  if (can) {
    CanRunResult c;
    c.file = opt.can->file;
    c.control_hz = sc.control_hz;
    c.imu_rate_hz = opt.can->system.imu.enabled ? opt.can->system.imu.rate_hz : 0.0;  // 0: the IMU is not on the bus
    c.reply_delay_us = opt.can->reply_delay_us;
    c.fd = opt.can->system.bus.fd;
    c.frames_to_devices = can->emu_node->counters().rx_frames;
    c.frames_to_firmware = can->fw_node->counters().rx_frames;
    c.unrouted = can->backend.counters().unrouted.total_rejected();
    c.unclaimed = can->emu.counters().unclaimed;
    for (int i = 0; i < 3; ++i) {
      c.device_rejected += can->emu.device_counters(i).rx.total_rejected();
      c.timeouts += can->emu.device_counters(i).timeouts;
    }
    c.tx_refused = can->backend.tx_counters().total_failed();
    c.hold_error = stats_of(hold);
    res.can = c;
  }

  // Expectations.
  auto fail = [&](const std::string& s) { res.expectation_failures.push_back(s); };
  if (!res.active_at) fail("the loop never went active");
  if (sc.expect.peak_error_deg && !(res.error.max <= *sc.expect.peak_error_deg))
    fail("peak pointing error " + std::to_string(res.error.max) + " deg > expected " + std::to_string(*sc.expect.peak_error_deg));
  if (sc.expect.rms_error_deg && !(res.error.rms <= *sc.expect.rms_error_deg))
    fail("rms pointing error " + std::to_string(res.error.rms) + " deg > expected " + std::to_string(*sc.expect.rms_error_deg));
  if (sc.expect.p99_error_deg && !(res.error.p99 <= *sc.expect.p99_error_deg))
    fail("p99 pointing error " + std::to_string(res.error.p99) + " deg > expected " + std::to_string(*sc.expect.p99_error_deg));
  if (sc.expect.faults) {
    std::vector<std::string> seen;
    for (const Event& ev : res.events)
      if (ev.state == "fault" && std::find(seen.begin(), seen.end(), ev.reason) == seen.end()) seen.push_back(ev.reason);
    for (const std::string& want : *sc.expect.faults)
      if (std::find(seen.begin(), seen.end(), want) == seen.end()) fail("expected fault " + want + " did not occur");
    for (const std::string& got : seen)
      if (std::find(sc.expect.faults->begin(), sc.expect.faults->end(), got) == sc.expect.faults->end())
        fail("unexpected fault " + got);
  } else {
    for (const Event& ev : res.events)
      if (ev.state == "fault") {
        fail("unexpected fault " + ev.reason + " at " + std::to_string(ev.t) + " s");
        break;
      }
  }
  if (sc.expect.final_state && res.final_state != *sc.expect.final_state)
    fail("final state " + res.final_state + ", expected " + *sc.expect.final_state);
  return res;
}

// file:line of the scenario's `model` key, for the messages about the model it names.
std::string model_where(const Scenario& sc) {
  return sc.model_line > 0 ? sc.file + ":" + std::to_string(sc.model_line) : sc.file;
}

}  // namespace

RunResult run_scenario(const Scenario& scenario, const RunOptions& opt) {
  const host::UrdfChain chain = host::load_urdf_file(scenario.model, scenario.tool);
  const int n = chain.joints();
  if (opt.can) {
    if (n != 3) throw ScenarioError(model_where(scenario) + ": model " + scenario.model + " has " + std::to_string(n) +
                                    " moving joints; the CAN path runs 3-axis gimbals");
    if (opt.use_float) throw ScenarioError("the CAN path runs the double loop only");
    if (!(opt.can->system.control_rate_hz > 0)) throw ScenarioError(opt.can->file + ": control_rate_hz must be > 0");
    Scenario sc = scenario;  // the loop runs at the CAN configuration's rate
    sc.control_hz = opt.can->system.control_rate_hz;
    return run<double, 3>(sc, chain, opt);
  }
  const Scenario& sc = scenario;
#ifdef GIMBAL_SANITIZED_BUILD
  // The sanitised test build compiles the 3-axis double runner only (CI time); the release
  // build has all four.
  if (opt.use_float) throw ScenarioError("this build (sanitised) runs the double loop only");
  if (n == 3) return run<double, 3>(sc, chain, opt);
  if (n == 2) throw ScenarioError(model_where(sc) + ": this build (sanitised) runs 3-axis models only");
#else
  if (n == 3) return opt.use_float ? run<float, 3>(sc, chain, opt) : run<double, 3>(sc, chain, opt);
  if (n == 2) return opt.use_float ? run<float, 2>(sc, chain, opt) : run<double, 2>(sc, chain, opt);
#endif
  throw ScenarioError(model_where(sc) + ": model " + sc.model + " has " + std::to_string(n) +
                      " moving joints; the SIL runs 2- and 3-axis gimbals");
}

}  // namespace gimbal::sil
