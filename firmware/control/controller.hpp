// One control tick (docs/architecture.md, "One control tick"): estimate, setpoint, pose law,
// dynamics and rate law, supervisor. Fixed size for N joints, templated on the scalar,
// allocation-free, and no input can make it command a NaN torque.
#pragma once

#include "command_history.hpp"
#include "estimator.hpp"
#include "pose_law.hpp"
#include "rate_law.hpp"
#include "setpoint.hpp"
#include "supervisor.hpp"

#include <limits>

namespace gimbal::control {

template <typename S, int N> struct Inputs {
  hal::TimeNs now_ns = 0;
  hal::ImuSample<S> imu{};
  bool imu_new = false;  ///< imu holds a sample not seen by a previous tick
  hal::JointStates<S, N> joints{};
  /// The autopilot's view of the vehicle, or nullptr when it sends none.
  const hal::VehicleState<S>* vehicle = nullptr;
};

template <typename S, int N> struct Outputs {
  VecN<S, N> torque = VecN<S, N>::Zero();  ///< joint torque commands [N m]; zero unless drives_enabled
  bool drives_enabled = false;
  hal::Lifecycle state = hal::Lifecycle::inactive;
  FaultReason reason = FaultReason::none;  ///< held while in fault
  Mode mode = Mode::lock;
  // Telemetry.
  Mat3<S> tool_estimate = Mat3<S>::Identity();  ///< R_t estimated
  Mat3<S> desired = Mat3<S>::Identity();        ///< R_d
  Vec3<S> rate_estimate = Vec3<S>::Zero();      ///< omega_t estimated, in {t}
  Vec3<S> rate_command = Vec3<S>::Zero();       ///< omega_c, in {t}
  Vec3<S> pose_error = Vec3<S>::Zero();         ///< e_R
  S pointing_error = S(0);                      ///< |e_R| against the estimate [rad]
  S manipulability = S(0);
  bool saturated = false;
  bool estimator_ready = false;
  std::uint32_t rejected_commands = 0;
};

template <typename S, int N> class Controller {
 public:
  /// Unconfigured: every tick returns inactive with no torque until configure() succeeds. Cold
  /// (optimised for size; it runs once): the members' initialisers are most of a large object,
  /// and unrolled for speed they were 5 KB of a Cortex-M4F image's 64 KiB.
  [[gnu::cold]] Controller() {}
  /// Validates and takes the configuration and the controller's model (copied, finalized by
  /// the caller). Returns nullptr, or the first bad field and why; the controller then stays
  /// inactive.
  [[gnu::cold]] const char* configure(const ControllerConfig<S, N>& config, const Model<S, N>& model) {
    configured_ = false;
    if (const char* err = validate<S, N>(config)) return err;
    config_ = config;
    model_ = model;
    const Gains<S> g = gains_from_bandwidth<S>(config.tuning);
    estimator_.configure(config.estimator);
    base_.configure(config.estimator, config.rate_hz);
    setpoint_.configure(config.setpoint, config.rate_hz);
    pose_.configure(config.pose_law, g.k, config.max_pose_rate);
    rate_.configure(config, model_, data_);
    // update_blocked's zones: inside each limit by limit_zone (0: never; none for a joint too
    // short for two zones and room between them, nor for a joint without limits).
    for (int i = 0; i < N; ++i) {
      const S l = model_.lower(i), u = model_.upper(i), z = config.limit_zone;
      const bool zoned = z > S(0) && u - l > S(4) * z;
      const S inf = std::numeric_limits<S>::infinity();
      zone_upper_(i) = zoned ? u - z : inf;
      zone_lower_(i) = zoned ? l + z : -inf;
      // The distance a joint needs to stop at half the acceleration its torque limit gives at
      // the zero pose: qd^2 / a_max (the rate law's axis inertia, M_ii(0)).
      brake_(i) = rate_.axis_inertia()(i) / rate_.torque_limit()(i);
    }
    supervisor_.configure(config.supervisor, model_);
    // A joint state is carried to the tick's instant up to this age (tick(); within int32 ns).
    joint_age_max_ns_ = std::uint32_t(config.supervisor.joint_timeout_ns < 1'000'000'000 ? config.supervisor.joint_timeout_ns
                                                                                         : 1'000'000'000);
    dt_ = S(1) / config.rate_hz;
    home_tool_ = forward_kinematics<S, N>(model_, data_, VecN<S, N>::Zero()).R;  // R_{0t}(0)
    setpoint_.set_home(home_tool_);
    state_ = hal::Lifecycle::inactive;
    reason_ = FaultReason::none;
    activated_once_ = false;
    probe_ = Probe::off;
    heading_aligned_ = false;
    last_vehicle_ns_ = 0;
    predictor_.reset();
    compensate_ = config.estimator.latency_compensation && config.rate_law == RateLaw::computed_torque;
    configured_ = true;
    return nullptr;
  }

  /// Ask to go active (after calibration, when no fault condition holds).
  void start() { start_requested_ = true; }
  /// Go inactive: drives off, no torque.
  void stop() {
    start_requested_ = false;
    state_ = hal::Lifecycle::inactive;
  }
  /// Ask to leave the fault state once its cause has been gone for supervisor.recovery_time
  /// (a request made while the cause is still present is refused: ask again later).
  void clear_fault() { clear_requested_ = true; }
  /// A drive refused to enable (the HAL runner reports it).
  void report_enable_failure() { enter_fault(FaultReason::enable_failed, last_now_); }

  /// A user command. Returns false (and counts it) when it carries a NaN or inf.
  bool command(const Command<S>& c) {
    const bool ok = std::isfinite(c.pan_rate) && std::isfinite(c.tilt_rate) && std::isfinite(c.roll_rate) &&
                    c.quaternion_wxyz.allFinite() && c.quaternion_wxyz.norm() > S(0.5);
    if (!ok) {
      ++out_.rejected_commands;
      return false;
    }
    setpoint_.command(c);
    probe_ = Probe::off;  // the user's command ends the start-up probe
    return true;
  }

  const Outputs<S, N>& tick(const Inputs<S, N>& in) {
    last_now_ = in.now_ns;
    out_.torque.setZero();
    out_.drives_enabled = false;
    if (!configured_) {
      out_.state = hal::Lifecycle::inactive;
      return out_;
    }
    // Joint states, sanitised (the supervisor faults on non-finite ones; keep the last good), the
    // angle carried to the tick's instant at the joint's rate: over a bus the reply is up to a
    // tick old (3 ms at 333 Hz: 0.36 deg of a yaw turning at 120 deg/s, which the base estimate
    // and the autopilot's heading aid would take as the camera's). A state older than the joint
    // timeout is the supervisor's to refuse. (The age in 32 bits, the 64-bit times' difference
    // modulo 2^32: exact up to 4.3 s, far past any timeout; a state from the future wraps large.)
    for (int i = 0; i < N; ++i) {
      const hal::JointState<S>& j = in.joints[std::size_t(i)];
      if (all_finite(j.position, j.velocity)) {
        const std::uint32_t age = std::uint32_t(in.now_ns) - std::uint32_t(j.timestamp_ns);
        q_(i) = age - 1u < joint_age_max_ns_ ? j.position + j.velocity * (S(age) * S(1e-9)) : j.position;
        qd_(i) = j.velocity;
      }
    }
    const bool active = state_ == hal::Lifecycle::active;
    if (active) {
      if (setpoint_.recentering()) {
        recenter_path();  // (borrows data_ before this tick's kinematics)
      } else {
        path_on_ = false;
      }
    }
    const FaultReason cause = supervisor_.check(in.now_ns, in.imu, in.imu_new, in.joints, out_.pointing_error, active);

    // Estimate (eq 100-102).
    const hal::VehicleState<S>* vehicle =
        in.vehicle != nullptr && in.vehicle->valid && in.now_ns - in.vehicle->timestamp_ns <= config_.vehicle_timeout_ns &&
                in.vehicle->acceleration.allFinite() && in.vehicle->rate.allFinite()
            ? in.vehicle
            : nullptr;
    const bool aiding = vehicle != nullptr && vehicle->has_acceleration;
    estimator_.set_aided(aiding);
    tool_kinematics<S, N>(model_, data_, q_);
    if (in.imu_new && cause != FaultReason::non_finite_input) {
      hal::ImuSample<S> imu = in.imu;  // on the clock of its instant
      imu.timestamp_ns = sample_instant(in.imu.timestamp_ns);
      // The instant the latency compensation predicts from: a good sample's.
      if (compensate_ && imu.valid && imu.gyro.allFinite() && imu.accel.allFinite())
        predictor_.take(imu.timestamp_ns, in.now_ns);
      // Aided, the lever arm's acceleration is recorded beside the specific force (below, after
      // the base estimate), so that aid() compares the vehicle origin's.
      estimator_.set_commanded_turn(active && reference_turns());
      estimator_.update(imu, Vec3<S>::Zero(), data_.tool.R);
      if (in.imu.valid && in.imu.accel.allFinite()) accel_ = in.imu.accel;
    }
    if (aiding && vehicle->timestamp_ns > last_vehicle_ns_) {
      // A fresh autopilot message: its acceleration is the mean over the interval since its
      // previous one (or a nominal 20 ms for the first after a gap).
      const hal::TimeNs window = last_vehicle_ns_ > 0 && vehicle->timestamp_ns - last_vehicle_ns_ <= 100'000'000
                                     ? vehicle->timestamp_ns - last_vehicle_ns_
                                     : hal::TimeNs(20'000'000);
      const Vec3<S> up(S(0), S(0), config_.estimator.gravity);
      estimator_.aid(vehicle->timestamp_ns - window, vehicle->timestamp_ns, Vec3<S>(vehicle->acceleration + up));
    }
    if (vehicle != nullptr) last_vehicle_ns_ = vehicle->timestamp_ns > last_vehicle_ns_ ? vehicle->timestamp_ns : last_vehicle_ns_;
    out_.estimator_ready = estimator_.ready();
    base_.update(data_.tool, data_.body_jacobian, qd_, estimator_.orientation(), estimator_.rate(), accel_,
                 vehicle != nullptr && vehicle->quaternion_wxyz.allFinite() ? vehicle : nullptr);
    // The lever arm's acceleration lags by the differentiator's delay: recorded at the time it is of.
    if (aiding) estimator_.record_compensation(in.now_ns - base_.lag_ns(), base_.lever_acceleration());
    // The autopilot's attitude, when it sends one, defines the world's heading: aligned at once
    // before the first activation, then followed slowly (the gyro holds yaw in between).
    if (vehicle != nullptr && estimator_.ready() && vehicle->quaternion_wxyz.allFinite() &&
        vehicle->quaternion_wxyz.norm() > S(0.5)) {
      // The autopilot's attitude is as old as its timestamp: bring it to now with our own base
      // rate (a 20 ms old heading during a 120 deg/s yaw is 2.4 deg off).
      S age = hal::seconds<S>(in.now_ns - vehicle->timestamp_ns);
      age = age < S(0) ? S(0) : (age > S(0.2) ? S(0.2) : age);
      const Mat3<S> Rv = so3::from_quaternion_wxyz<S>(Vec4<S>(vehicle->quaternion_wxyz.normalized())) *
                         so3::exp<S>(Vec3<S>(base_.motion().twist.template head<3>() * age));
      const Mat3<S> Rref = Rv * data_.tool.R;
      if (!heading_aligned_ && !activated_once_) {
        estimator_.align_heading(Rref, S(1));
        heading_aligned_ = true;
      } else if (heading_aligned_) {
        estimator_.align_heading(Rref, S(6.283185307179586) * config_.estimator.heading_crossover_hz * dt_);
      }
    }
    predict(in.now_ns);
    const Mat3<S> R0 = base_.motion().pose.R;

    // Lifecycle.
    switch (state_) {
      case hal::Lifecycle::inactive:
        if (start_requested_ && estimator_.ready() && cause == FaultReason::none) activate(R0);
        break;
      case hal::Lifecycle::active:
        if (cause != FaultReason::none) enter_fault(cause, in.now_ns);
        break;
      case hal::Lifecycle::fault:
        if (cause != FaultReason::none) {
          clear_since_ = -1;
          clear_requested_ = false;  // a request while the cause persists is refused, not queued
        } else {
          if (clear_since_ < 0) clear_since_ = in.now_ns;
          if ((clear_requested_ || config_.supervisor.auto_recover) &&
              in.now_ns - clear_since_ >= config_.supervisor.recovery_ns && estimator_.ready()) {
            clear_requested_ = false;
            activate(R0);
          }
        }
        break;
    }

    Vec3<S> commanded = Vec3<S>::Zero();  // the tool acceleration this tick's torque asks for
    if (state_ == hal::Lifecycle::active) {
      if (N < 3 || blocked_ != 0) follow_unreachable();
      if (probe_ != Probe::off) probe(in.now_ns);
      const Reference<S>& ref = setpoint_.step(R0, mul<S>(R0, Vec3<S>(base_.motion().twist.template head<3>())));
      const PoseCommand<S> pc = pose_.compute(predicted_attitude(in.now_ns), ref);
      if (blocked_ != 0 || near_a_limit()) update_blocked(pc.rate);
      const RateOutput<S, N>& ro =
          rate_.compute(model_, data_, base_.motion(), qd_, pc.rate, pc.rate_dot, tool_rate_, &q_, blocked_);
      if (!ro.torque.allFinite()) {
        enter_fault(FaultReason::non_finite_output, in.now_ns);
      } else {
        out_.torque = ro.torque;
        out_.drives_enabled = true;
        commanded = ro.tool_accel;
      }
      out_.desired = ref.R;
      out_.rate_command = pc.rate;
      out_.pose_error = pc.error;
      out_.pointing_error = pc.angle;
      out_.saturated = ro.saturated;
      out_.manipulability = ro.manipulability;
    } else if (state_ == hal::Lifecycle::fault && config_.supervisor.action == FaultAction::hold &&
               reason_ != FaultReason::enable_failed && joints_usable(in)) {
      hold();
    }
    if (state_ != hal::Lifecycle::active) out_.pointing_error = S(0);
    out_.state = state_;
    out_.reason = reason_;
    out_.mode = setpoint_.mode();
    out_.tool_estimate = estimator_.orientation();
    out_.rate_estimate = tool_rate_;
    if (compensate_) predictor_.push(in.now_ns, commanded);
    return out_;
  }

  const Outputs<S, N>& outputs() const { return out_; }
  hal::Lifecycle state() const { return state_; }
  FaultReason reason() const { return reason_; }
  const AttitudeEstimator<S>& estimator() const { return estimator_; }
  const BaseEstimator<S, N>& base_estimator() const { return base_; }
  const RateController<S, N>& rate_controller() const { return rate_; }
  const SetpointGenerator<S>& setpoint() const { return setpoint_; }
  /// H = R_{0t}(0): the camera frame of the commands and reports is R_t H^T (Command).
  const Mat3<S>& home_orientation() const { return home_tool_; }
  const Model<S, N>& model() const { return model_; }
  const ControllerConfig<S, N>& config() const { return config_; }

 private:
  /// Whether the last tick's reference turns the camera (a slew, a pan: faster than 0.01 rad/s or
  /// accelerating faster than 0.1 rad/s^2; a held reference decays to zero).
  bool reference_turns() const {
    const Reference<S>& r = setpoint_.reference();
    return r.rate.squaredNorm() > S(1e-4) || r.rate_dot.squaredNorm() > S(1e-2);
  }

  /// An IMU sample's instant: its timestamp less estimator.imu_latency (saturated at the clock's start).
  hal::TimeNs sample_instant(hal::TimeNs stamp) const {
    const hal::TimeNs lat = config_.estimator.imu_latency_ns, lowest = std::numeric_limits<hal::TimeNs>::min();
    return stamp >= lowest + lat ? stamp - lat : lowest;
  }

  /// The tool's rate for the rate loop (tool_rate_): the estimator's, or with the latency
  /// compensated (never for the PID-only baseline, which has no model to predict with) the
  /// RatePredictor's.
  void predict(hal::TimeNs now) {
    tool_rate_ = compensate_ ? predictor_.predict(estimator_.rate(), now, state_ == hal::Lifecycle::active)
                             : estimator_.rate();
  }

  /// The camera's attitude at now: the IMU sample's, turned over the sample's age (with the latency
  /// compensated; without it the predictor takes no sample and this is the estimate) at the mean of
  /// its rate and the predicted one (trapezoid, in {t}). A camera slewing at 100 deg/s is 0.2 deg
  /// from its 2 ms-old sample.
  Mat3<S> predicted_attitude(hal::TimeNs now) const {
    const hal::TimeNs t = predictor_.sample_ns();
    if (!(t >= 0 && t < now)) return estimator_.orientation();
    const S h = S(0.5) * hal::seconds<S>(now - t);
    return mul<S>(estimator_.orientation(), so3::exp<S>(Vec3<S>(h * (estimator_.rate() + tool_rate_))));
  }

  [[gnu::cold]] void activate(const Mat3<S>& R0) {
    setpoint_.reset(estimator_.orientation(), R0);
    if (!activated_once_ && config_.recenter_on_start) {
      recenter_to_start_mode();
      probe_ = config_.bias_probe_angle > S(0) ? Probe::home : Probe::off;
      probe_since_ = -1;
    } else if (!activated_once_ && config_.start_mode != Mode::lock) {
      Command<S> c;
      c.mode = config_.start_mode;
      setpoint_.command(c);
    }
    activated_once_ = true;
    pose_.reset();
    rate_.reset();
    blocked_ = 0;
    supervisor_.reset_runaway();
    reason_ = FaultReason::none;
    clear_since_ = -1;
    state_ = hal::Lifecycle::active;
  }

  /// The start's recenter (and the probe's return): to the zero pose, then start_mode. Called in
  /// the tick, after its kinematics: the path starts at this tick's pose.
  void recenter_to_start_mode() {
    Command<S> c;
    c.mode = Mode::recenter;
    c.after_recenter = config_.start_mode;
    setpoint_.command(c);
    begin_recenter_path();
    setpoint_.set_recenter_pose(data_.tool.R, path_q_ == path_target_);  // this tick's pose: R_{0t}(q_)
  }

  /// A recenter moves along the joints: its goal is the vehicle's attitude times the tool's pose
  /// at joint angles that go from where it began straight to zero (a joint without limits to its
  /// nearest whole turn), at the slew's rate and acceleration on the farthest joint. The shortest
  /// turn of the camera, from a far pose (an unpowered gimbal at rest on its stops), can drive a
  /// limited joint past its limit on the way.
  [[gnu::cold]] void begin_recenter_path() {
    path_q_ = q_;
    for (int i = 0; i < N; ++i) {
      const S l = model_.lower(i), u = model_.upper(i), two_pi = S(6.283185307179586);
      const S turns = q_(i) / two_pi;  // (no libm round on the MCU; beyond 1e9 turns, stay)
      path_target_(i) = model_.limited(i)             ? (S(0) < l ? l : (S(0) > u ? u : S(0)))
                        : !(std::abs(turns) < S(1e9)) ? q_(i)
                                                      : two_pi * S(std::int32_t(turns >= S(0) ? turns + S(0.5) : turns - S(0.5)));
    }
    path_speed_ = S(0);
    path_on_ = true;
  }
  /// One tick of the recenter's path (at the tick's start, while active and recentering; it
  /// borrows data_ before the tick's kinematics).
  [[gnu::cold]] void recenter_path() {
    if (setpoint_.recenter_pending() || !path_on_) begin_recenter_path();
    const VecN<S, N> d = path_target_ - path_q_;
    const S left = d.cwiseAbs().maxCoeff(), a = config_.setpoint.max_acceleration;
    bool arrived = true;
    if (left > S(0)) {
      S v = path_speed_ + a * dt_;
      v = v < config_.setpoint.max_rate ? v : config_.setpoint.max_rate;
      const S brake = std::sqrt(S(2) * a * left);
      path_speed_ = v < brake ? v : brake;
      const S step = path_speed_ * dt_;
      arrived = step >= left;
      path_q_ = arrived ? path_target_ : VecN<S, N>(path_q_ + d * (step / left));
    }
    setpoint_.set_recenter_pose(forward_kinematics<S, N>(model_, data_, path_q_).R, arrived);
  }

  /// The start-up probe (docs/tuning.md, "Accelerometer bias"): the start's recenter turns the
  /// camera about one axis, which shows the accelerometer's bias across that axis only. While the
  /// vehicle still sits levelling, one joint turns the camera by bias_probe_angle about a second
  /// axis and back, each pose held still for kProbeHoldNs, so that the bias filter sees all of
  /// it before the flight. The joint is the one whose axis is most across the least-known
  /// direction, turned the way its limits allow. Skipped when the bias is known already, ended
  /// (back home) when the levelling ends, and by any user command.
  [[gnu::cold]] void probe(hal::TimeNs now) {
    const bool levelling = estimator_.levelling();
    const Mode m = setpoint_.mode();
    switch (probe_) {
      case Probe::off: break;
      case Probe::home:
        if (m == Mode::recenter) break;  // the recenter runs
        if (probe_since_ < 0) probe_since_ = now;
        if (!levelling) {
          probe_ = Probe::off;
        } else if (now - probe_since_ >= kProbeHoldNs) {
          // Only when the levelling has room for the whole probe: out, held, back and held.
          const S turn = config_.bias_probe_angle / config_.setpoint.max_rate +
                         config_.setpoint.max_rate / config_.setpoint.max_acceleration;
          const bool room = estimator_.levelling_left() >= S(2) * (turn + S(1e-9) * S(kProbeHoldNs)) + S(0.3);
          probe_ = room && start_probe() ? Probe::away : Probe::off;
          probe_since_ = -1;
        }
        break;
      case Probe::away:
        if (probe_since_ < 0 &&
            so3::log<S>(Mat3<S>(setpoint_.goal() * setpoint_.reference().R.transpose())).norm() <
                config_.setpoint.recenter_tolerance &&
            setpoint_.reference().rate.norm() < S(0.05))
          probe_since_ = now;  // at the probe's pose
        if (!levelling || (probe_since_ >= 0 && now - probe_since_ >= kProbeHoldNs)) {
          recenter_to_start_mode();
          probe_ = Probe::back;
        }
        break;
      case Probe::back:
        if (m != Mode::recenter) probe_ = Probe::off;
        break;
    }
  }
  [[gnu::cold]] bool start_probe() {
    Vec3<S> v;
    if (!estimator_.bias_unobserved(v, S(0.5))) return false;
    const S angle = config_.bias_probe_angle, margin = S(0.1);
    int best = -1;
    S best_score = S(0.3), sign = S(1);
    for (int i = 0; i < N; ++i) {
      const Vec3<S> a = data_.body_jacobian.template block<3, 1>(0, i);
      const S n = a.norm();
      if (!(n > S(0.5))) continue;
      const S score = (a / n).cross(v).norm();
      const bool up = q_(i) + angle <= model_.upper(i) - margin, down = q_(i) - angle >= model_.lower(i) + margin;
      if (score > best_score && (up || down)) {
        best = i;
        best_score = score;
        sign = up ? S(1) : S(-1);
      }
    }
    if (best < 0) return false;
    const Vec3<S> a = data_.body_jacobian.template block<3, 1>(0, best).normalized();
    const Mat3<S> goal = so3::exp<S>(Vec3<S>(sign * angle * (estimator_.orientation() * a))) * setpoint_.reference().R;
    setpoint_.command_goal(goal);
    return true;
  }

  /// A joint closer to its limit than it needs to stop (qd^2 / a_max at its measured rate out,
  /// at most limit_zone) is blocked while the command would turn it further (the joint rate its
  /// axis alone would need for the commanded tool rate relative to the base,
  /// a_i . (w_c - R_0t^T w_0), pointing out by more than kBlockRate, or out at all once past the
  /// limit) and released when that rate points back in by more than kBlockRate (between the two
  /// it stays as it was: the base's vibration alone does not toggle it); never while
  /// recentering. A joint slowed by its command to a goal at its limit so reaches the goal. A
  /// blocked joint is held where it stopped (RateController::hold_blocked) and the error only it
  /// could remove goes to the setpoint (follow_unreachable): a yaw limited to +-90 deg stops at
  /// its limit and lets the heading go with the vehicle, where the vehicle's turn drove it past
  /// the limit (a fault).
  [[gnu::cold]] void update_blocked(const Vec3<S>& w_c) {
    if (setpoint_.recentering()) {  // its path goes along the joints, inside their limits
      blocked_ = 0;
      return;
    }
    const Vec3<S> w = w_c - base_rate_in_tool<S, N>(data_, base_.motion().twist.template head<3>());
    for (int i = 0; i < N; ++i) {
      const unsigned bit = 1u << i;
      const S side = q_(i) > zone_upper_(i) ? S(1) : q_(i) < zone_lower_(i) ? S(-1) : S(0);
      const S out = side * data_.body_jacobian.template block<3, 1>(0, i).dot(w);
      const S left = side > S(0) ? model_.upper(i) - q_(i) : q_(i) - model_.lower(i);  // < 0: past
      const S v = side * qd_(i);  // its rate out
      const bool stopping = left < (v > S(0) ? v * v * brake_(i) : S(0));
      if (side == S(0) || out < -kBlockRate) {
        blocked_ &= ~bit;
      } else if ((out > kBlockRate && stopping) || (left < S(0) && out > S(0))) {
        blocked_ |= bit;
      }
    }
  }

  /// Whether a joint is within limit_zone of a limit (update_blocked has then something to do).
  bool near_a_limit() const {
    bool near = false;
    for (int i = 0; i < N; ++i) near = near || q_(i) > zone_upper_(i) || q_(i) < zone_lower_(i);
    return near;
  }

  /// Fewer than 3 axes, or a joint blocked at its limit: the part of the pose error that no
  /// (free) joint's motion can remove (outside the span of J_omega's free columns, in {t}) goes
  /// to the setpoint each tick, which turns its reference and goals with it. A 2-axis gimbal so
  /// holds roll and tilt and lets its heading go with the vehicle, instead of winding up an error
  /// it cannot correct (and faulting on it as a runaway).
  [[gnu::cold]] void follow_unreachable() {
    const Mat3<S>& Rt = estimator_.orientation();
    const Mat3<S>& Rr = setpoint_.reference().R;
    const Vec3<S> e = so3::log<S>(Mat3<S>(Rt.transpose() * Rr));  // eq 97's error, in {t}
    const Mat3N<S, N> J = free_columns<S, N>(data_.body_jacobian.template topRows<3>(), blocked_);
    Eigen::Matrix<S, N, 3> Jinv;  // as the rate law maps a tool rate to the joints
    damped_inverse<S, N>(J, config_.jacobian_damping, config_.jacobian_threshold, Jinv, nullptr, nullptr, blocked_);
    const Vec3<S> e_u = e - J * VecN<S, N>(Jinv * e);
    if (!e_u.allFinite()) return;
    // R_r exp(-e_u) = exp(-R_r e_u) R_r: the turn in the world frame.
    setpoint_.turn(so3::exp<S>(Vec3<S>(-(Rr * e_u))));
  }

  void enter_fault(FaultReason r, hal::TimeNs now) {
    state_ = hal::Lifecycle::fault;
    reason_ = r;
    clear_since_ = -1;
    clear_requested_ = false;
    q_hold_ = q_;
    (void)now;
  }

  // Holding needs every drive fresh, finite and healthy, whatever the first cause was.
  bool joints_usable(const Inputs<S, N>& in) const {
    for (const hal::JointState<S>& j : in.joints) {
      if (!j.valid || j.fault != hal::DriveFault::none || !std::isfinite(j.position) || !std::isfinite(j.velocity) ||
          in.now_ns - j.timestamp_ns > config_.supervisor.joint_timeout_ns)
        return false;
    }
    return true;
  }

  // Fault action "hold": joint-space PD about the fault-instant angles, gravity compensated.
  [[gnu::cold]] void hold() {
    const VecN<S, N> m = rate_.axis_inertia();
    const S kp = config_.supervisor.hold_stiffness, kd = config_.supervisor.hold_damping * S(2) * std::sqrt(kp);
    // g(q): the rigid-body torque of a resting base and joints, on this tick's joint transforms.
    BaseMotion<S> still{};
    still.pose.R = base_.motion().pose.R;
    const VecN<S, N> z = VecN<S, N>::Zero();
    const VecN<S, N> g = rigid_body_torque<S, N>(model_, data_, still, z, z);
    VecN<S, N> t = g + m.cwiseProduct(kp * (q_hold_ - q_) - kd * qd_);
    const VecN<S, N>& lim = rate_.torque_limit();
    for (int i = 0; i < N; ++i) t(i) = std::isfinite(t(i)) ? std::max(-lim(i), std::min(lim(i), t(i))) : S(0);
    out_.torque = t;
    out_.drives_enabled = true;
  }

  ControllerConfig<S, N> config_{};
  Model<S, N> model_{};
  Data<S, N> data_{};
  // The latency compensation (RatePredictor: the last ticks' commands, the last IMU sample's
  // instant, the disturbance); the tool's rate for the rate loop (predict()).
  RatePredictor<S> predictor_;
  bool compensate_ = false;
  Vec3<S> tool_rate_ = Vec3<S>::Zero();
  AttitudeEstimator<S> estimator_{};
  BaseEstimator<S, N> base_{};
  SetpointGenerator<S> setpoint_{};
  PoseController<S> pose_{};
  RateController<S, N> rate_{};
  Supervisor<S, N> supervisor_{};
  Outputs<S, N> out_{};
  VecN<S, N> q_ = VecN<S, N>::Zero(), qd_ = VecN<S, N>::Zero(), q_hold_ = VecN<S, N>::Zero();
  Vec3<S> accel_ = Vec3<S>(S(0), S(0), S(9.81));
  Mat3<S> home_tool_ = Mat3<S>::Identity();
  S dt_ = S(0.001);
  hal::Lifecycle state_ = hal::Lifecycle::inactive;
  FaultReason reason_ = FaultReason::none;
  hal::TimeNs clear_since_ = -1, last_now_ = 0, last_vehicle_ns_ = 0;
  std::uint32_t joint_age_max_ns_ = 0;  ///< the oldest joint state tick() carries to its instant [ns]
  // The recenter's path along the joints (begin_recenter_path).
  VecN<S, N> path_q_ = VecN<S, N>::Zero(), path_target_ = VecN<S, N>::Zero();
  S path_speed_ = S(0);  ///< the farthest joint's speed along the path [rad/s]
  bool path_on_ = false;
  unsigned blocked_ = 0;  ///< joints held at their limit, one bit each (update_blocked)
  /// Where each joint's zones begin (limit -+ limit_zone; +-inf: none) [rad].
  VecN<S, N> zone_upper_ = VecN<S, N>::Constant(std::numeric_limits<S>::infinity());
  VecN<S, N> zone_lower_ = VecN<S, N>::Constant(-std::numeric_limits<S>::infinity());
  static constexpr S kBlockRate = S(0.05);  ///< update_blocked's hysteresis [rad/s]
  VecN<S, N> brake_ = VecN<S, N>::Zero();   ///< M_ii(0) / torque limit: qd^2 times this is the stop [rad]
  enum class Probe : std::uint8_t { off, home, away, back };
  static constexpr hal::TimeNs kProbeHoldNs = 800'000'000;  ///< each probe pose held still this long
  Probe probe_ = Probe::off;
  hal::TimeNs probe_since_ = -1;
  bool configured_ = false, start_requested_ = false, clear_requested_ = false, activated_once_ = false,
       heading_aligned_ = false;
};

}  // namespace gimbal::control
