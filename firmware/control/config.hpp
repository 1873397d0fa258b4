// Configuration of the control loop: rates, gains derived from bandwidths, limits,
// estimator and supervisor settings. Plain data with sane defaults for a 3-axis camera
// gimbal at 1 kHz; validate() names the first bad field.
#pragma once

#include "core/model.hpp"
#include "hal/types.hpp"

#include <cstdint>

namespace gimbal::control {

/// Which form of the pose law (seed 3.1): eq 86 (error in the spatial frame) or eq 97
/// (error in the tool frame). Both give the same command at zero error.
enum class PoseLaw : std::uint8_t { spatial = 0, tool = 1 };

/// What the rate loop computes (seed 3.2).
enum class RateLaw : std::uint8_t {
  computed_torque = 0,  ///< eq 107-112: tau = h~ + M~ (Kp e_w + Ki int e_w) with the full model
  pid_only = 1,         ///< per-axis PI on the joint-mapped rate error, constant axis inertias, no feed-forward
};

/// What the supervisor does on a fault.
enum class FaultAction : std::uint8_t {
  torque_off = 0,  ///< disable the drives
  hold = 1,        ///< hold the joint angles of the fault instant with a joint-space PD (needs valid encoders)
};

/// User-facing tuning in bandwidths (docs/tuning.md).
template <typename S> struct Tuning {
  S rate_natural_frequency_hz = S(30);  ///< rate loop: omega_n of s^2 + Kp s + Ki
  S rate_damping = S(0.8);              ///< rate loop: zeta
  S pose_bandwidth_hz = S(6);           ///< pose loop: first-order bandwidth of e_R
};

/// The gains derived from Tuning (gains_from_bandwidth).
template <typename S> struct Gains {
  S kp = S(0);  ///< rate proportional gain [1/s]
  S ki = S(0);  ///< rate integral gain [1/s^2]
  S k = S(0);   ///< pose gain [1/s]
};

/// Kp = 2 zeta omega_n, Ki = omega_n^2 (exact-model rate loop: e-ddot + Kp e-dot + Ki e = 0),
/// K = 2 pi f_pose (eq 86/97 close e_R-dot = -K e_R).
template <typename S> inline Gains<S> gains_from_bandwidth(const Tuning<S>& t) {
  const S two_pi = S(6.283185307179586);
  const S wn = two_pi * t.rate_natural_frequency_hz;
  return Gains<S>{S(2) * t.rate_damping * wn, wn * wn, two_pi * t.pose_bandwidth_hz};
}

/// Ticks of commands the controller keeps to predict across the IMU's latency (CommandHistory).
inline constexpr int kCommandHistoryTicks = 32;

enum class Mode : std::uint8_t {
  lock = 0,      ///< hold the world orientation captured on entry
  follow = 1,    ///< follow the vehicle's heading (and optionally pitch) with deadband and time constant
  fpv = 2,       ///< follow the vehicle's whole attitude (first-person view), smoothed
  rate = 3,      ///< integrate rate commands: pan about world vertical, tilt and roll about the camera's axes
  angle = 4,     ///< go to and hold an orientation given in the world or the vehicle frame
  recenter = 5,  ///< return to the joints' zero pose relative to the vehicle, then lock or follow
};

inline const char* to_string(Mode m) {
  switch (m) {
    case Mode::lock: return "lock";
    case Mode::follow: return "follow";
    case Mode::fpv: return "fpv";
    case Mode::rate: return "rate";
    case Mode::angle: return "angle";
    case Mode::recenter: return "recenter";
  }
  return "unknown";
}

template <typename S> struct EstimatorConfig {
  S crossover_hz = S(0.02);        ///< complementary-filter crossover (accelerometer vs gyro)
  S bias_crossover_hz = S(0.004);  ///< gyro-bias integrator corner (Ki = w_b^2 of the filter)
  S accel_filter_hz = S(5);        ///< second-order low-pass of the accelerometer (rotor vibration) before use
  S accel_gate = S(0.05);          ///< use the accelerometer only when | |a| - g | / g below this
  S rate_gate = S(1.0);            ///< ... and the tool rate below this [rad/s]
  S calibration_s = S(2.0);        ///< start-up levelling and gyro calibration at rest [s]
  S rest_rate = S(0.02);           ///< max |gyro - mean| during calibration for "at rest" [rad/s]
  /// After the calibration, while the vehicle still sits on the ground: the accelerometer alone
  /// levels the estimate at levelling_crossover_hz, without the bias integrator and without the
  /// autopilot's noisier acceleration, for this long [s] (0: none). It ends early when the vehicle
  /// moves while the camera holds still (the magnitude out of the gate, or rotor ripple). The recenter turns the camera
  /// within it, and an accelerometer bias tilts the estimate by a different angle in the other
  /// pose: at the run's crossover that change took tens of seconds to settle.
  S levelling_s = S(5.0);
  S levelling_crossover_hz = S(0.5);
  /// The accelerometer's bias as a filter state (AccelBiasFilter): its prior standard deviation
  /// per axis [m/s^2] (0: not estimated, the complementary filter corrects the tilt alone), its
  /// random walk [m/s^2/sqrt(s)], and the vehicle's acceleration the filter expects, as white
  /// noise [m/s^2/sqrt(Hz)].
  S accel_bias_sigma = S(0.05);
  S accel_bias_walk = S(1e-4);
  S vehicle_accel_density = S(0.1);
  /// ... and the autopilot's acceleration's error, aided (aid()) [m/s^2/sqrt(Hz)].
  S autopilot_accel_density = S(0.08);
  /// ... and what the accelerometer reads beyond gravity at rest, while levelling [m/s^2/sqrt(Hz)].
  S levelling_accel_density = S(0.002);
  S heading_crossover_hz = S(0.02); ///< yaw slaved to the autopilot's heading at this crossover (when it sends attitude)
  S base_accel_filter_hz = S(30);  ///< low-pass of the base linear acceleration estimate
  S base_angular_accel_filter_hz = S(40);  ///< cut-off of the base angular-acceleration differentiator
  /// First-order low-pass on the differentiators' inputs (the base and joint rates), 0: none.
  S base_rate_filter_hz = S(40);
  S gravity = S(9.81);             ///< |g| [m/s^2]
  S max_dt = S(0.02);              ///< longer gaps between IMU samples are not integrated [s]
  /// From an IMU sample's instant to its HAL timestamp [ns]: 0 when the backend stamps the
  /// instant (the plant simulator), the sensor's filter delay plus the transport when it stamps
  /// the reception (a CAN IMU: the frame's receive time).
  std::int64_t imu_latency_ns = 0;
  /// Bring the tool's rate from the IMU sample's instant to the tick's: the sample's rate plus
  /// what the commands given since add by the computed-torque law's model (a Smith predictor). The
  /// motors' own effect on the camera then enters the rate loop without the IMU's latency
  /// (docs/tuning.md, "IMU latency"); false (and always for the PID-only baseline): the estimate
  /// as of the sample drives the loops.
  bool latency_compensation = true;
  /// aid(): the IMU's world-frame specific force is kept in bins this long (128 of them: the
  /// autopilot's latency plus averaging window must stay below 128 x this) [ns]; at most 16 ms
  /// (below 2^24 ns: the bins are found by 32-bit divisions, core/long_division.hpp)
  std::int64_t aid_bin_ns = 2'000'000;
};

template <typename S> struct SetpointConfig {
  S max_rate = S(3.0);             ///< slew-rate limit of the reference [rad/s]
  S max_acceleration = S(30.0);    ///< acceleration limit of the reference [rad/s^2]
  S follow_deadband = S(0.035);    ///< follow: yaw/pitch deadband [rad] (2 deg)
  S follow_time_constant = S(0.5); ///< follow: time constant outside the deadband [s]
  S fpv_time_constant = S(0.15);   ///< FPV: time constant [s]
  S command_rate_limit = S(3.0);   ///< rate commands are clamped to this [rad/s]
  S recenter_tolerance = S(0.005); ///< recenter is done when within this angle [rad]
};

template <typename S> struct SupervisorConfig {
  std::int64_t imu_timeout_ns = 5'000'000;    ///< no IMU sample for this long -> fault
  std::int64_t joint_timeout_ns = 5'000'000;  ///< no drive reply for this long -> fault
  S limit_margin = S(0.0175);                 ///< beyond the model's joint limits by this -> fault [rad]
  S max_temperature = S(90);                  ///< drive temperature [deg C]
  S runaway_error = S(0.35);                  ///< pointing error (estimated) above this ... [rad]
  std::int64_t runaway_time_ns = 300'000'000; ///< ... for this long -> fault
  S runaway_velocity_factor = S(1.5);         ///< joint rate above factor x velocity limit -> fault
  std::int64_t recovery_ns = 500'000'000;     ///< the cause must be gone this long before re-arming
  bool auto_recover = false;                  ///< re-arm by itself (else clear_fault() is needed)
  FaultAction action = FaultAction::torque_off;
  S hold_stiffness = S(20);                   ///< hold: joint PD bandwidth-like gains [1/s^2 scaled by M_ii]
  S hold_damping = S(1.0);
};

template <typename S, int N> struct ControllerConfig {
  S rate_hz = S(1000);  ///< control rate; tick() assumes it for integration
  Tuning<S> tuning{};
  PoseLaw pose_law = PoseLaw::tool;
  RateLaw rate_law = RateLaw::computed_torque;
  /// Torque limit per joint [N m]; the smaller of this and the model's effort limit applies.
  VecN<S, N> torque_limit = VecN<S, N>::Constant(S(1.5));
  S max_pose_rate = S(6.0);          ///< |K e_R| is clamped to this [rad/s]
  S max_integral_accel = S(200.0);   ///< |Ki int e_w| clamp [rad/s^2]
  S jacobian_damping = S(0.1);       ///< damped inverse: lambda_max in J^T (J J^T + lambda^2 I)^-1
  S jacobian_threshold = S(0.15);    ///< ... applied when sqrt(det(J J^T)) falls below this
  S null_space_damping = S(5.0);     ///< joint-rate damping in the null space of J_omega (N > 3, or near a singularity) [1/s]
  /// A joint within this of its limit that the command would turn further is held there, and the
  /// error only it could remove goes to the setpoint (Controller::update_blocked; 0: off) [rad].
  S limit_zone = S(0.05);
  bool angular_accel_feedforward = true;  ///< use the reference's omega-dot (the seed assumes it zero)
  /// Computed torque: feed the model's joint friction forward (eq 72) at the reference joint rates.
  bool friction_feedforward = true;
  S friction_velocity = S(0.01);  ///< ... its Coulomb step smoothed as tanh(qd / this) [rad/s]
  /// On the first activation, go to the joints' zero pose (camera level and forward, what a
  /// gimbal does at power-up) and lock there; else lock where the camera hangs.
  bool recenter_on_start = true;
  /// The mode once active: after the start's recenter (and probe), or at once without the
  /// recenter (lock, follow or fpv).
  Mode start_mode = Mode::lock;
  /// ... and then, while the estimator levels, turn the camera by this angle about a second axis
  /// and back, so that the accelerometer's bias is known in every direction (Controller::probe;
  /// 0: no probe) [rad].
  S bias_probe_angle = S(1.0471975511965976);  // 60 deg
  /// The autopilot's vehicle state is ignored once older than this (it stopped sending).
  std::int64_t vehicle_timeout_ns = 500'000'000;
  EstimatorConfig<S> estimator{};
  SetpointConfig<S> setpoint{};
  SupervisorConfig<S> supervisor{};
};

/// Returns nullptr when the configuration is usable, else the name of the first bad field
/// and why ("tuning.rate_natural_frequency_hz: must be below rate_hz / 10"). (Cold, as
/// Controller::configure.)
/// The damping of the base estimator's differentiators (BaseEstimator).
inline constexpr double kDifferentiatorZeta = 0.8;
/// Their delay at low frequencies [s]: 2 zeta / omega_n, plus 1 / omega_c with the inputs' low-pass.
template <typename S> inline S differentiator_lag(const EstimatorConfig<S>& e) {
  const S two_pi = S(6.283185307179586);
  return S(2 * kDifferentiatorZeta) / (two_pi * e.base_angular_accel_filter_hz) +
         (e.base_rate_filter_hz > S(0) ? S(1) / (two_pi * e.base_rate_filter_hz) : S(0));
}

/// validate()'s two commonest checks, out of line (each inlined copy cost a Cortex-M image about
/// 20 B): true when x is NaN, beyond 1e30, or not above zero (fails_positive) / below zero
/// (fails_non_negative).
template <typename S> [[gnu::cold, gnu::noinline]] bool fails_positive(S x) { return !(x > S(0) && x <= S(1e30)); }
template <typename S> [[gnu::cold, gnu::noinline]] bool fails_non_negative(S x) { return !(x >= S(0) && x <= S(1e30)); }

template <typename S, int N> [[gnu::cold]] inline const char* validate(const ControllerConfig<S, N>& c) {
  auto bad = [](S x) { return !(x == x) || x > S(1e30) || x < S(-1e30); };
  if (fails_positive<S>(c.rate_hz)) return "rate_hz: must be positive";
  const Tuning<S>& t = c.tuning;
  if (fails_positive<S>(t.rate_natural_frequency_hz))
    return "tuning.rate_natural_frequency_hz: must be positive";
  if (t.rate_natural_frequency_hz > c.rate_hz / S(10))
    return "tuning.rate_natural_frequency_hz: must be at most rate_hz / 10 (discrete-time stability)";
  if (fails_positive<S>(t.rate_damping) || t.rate_damping > S(5))
    return "tuning.rate_damping: must be in (0, 5]";
  if (fails_positive<S>(t.pose_bandwidth_hz))
    return "tuning.pose_bandwidth_hz: must be positive";
  if (t.pose_bandwidth_hz > t.rate_natural_frequency_hz / S(2))
    return "tuning.pose_bandwidth_hz: must be at most half the rate natural frequency (cascade separation)";
  for (int i = 0; i < N; ++i)
    if (fails_positive<S>(c.torque_limit(i))) return "torque_limit: every entry must be positive";
  if (fails_positive<S>(c.max_pose_rate)) return "max_pose_rate: must be positive";
  if (fails_positive<S>(c.max_integral_accel)) return "max_integral_accel: must be positive";
  if (fails_non_negative<S>(c.jacobian_damping)) return "jacobian_damping: must be >= 0";
  if (fails_positive<S>(c.friction_velocity)) return "friction_velocity: must be positive";
  if (fails_non_negative<S>(c.jacobian_threshold)) return "jacobian_threshold: must be >= 0";
  if (fails_non_negative<S>(c.limit_zone)) return "limit_zone: must be >= 0";
  const EstimatorConfig<S>& e = c.estimator;
  if (fails_positive<S>(e.crossover_hz) || e.crossover_hz > c.rate_hz / S(20))
    return "estimator.crossover_hz: must be positive and at most rate_hz / 20";
  if (fails_non_negative<S>(e.bias_crossover_hz) || e.bias_crossover_hz > e.crossover_hz)
    return "estimator.bias_crossover_hz: must be in [0, crossover_hz]";
  if (fails_positive<S>(e.accel_gate)) return "estimator.accel_gate: must be positive";
  if (fails_positive<S>(e.accel_filter_hz) || e.accel_filter_hz > c.rate_hz / S(4))
    return "estimator.accel_filter_hz: must be positive and at most rate_hz / 4";
  if (fails_positive<S>(e.rate_gate)) return "estimator.rate_gate: must be positive";
  if (e.aid_bin_ns < 100'000 || e.aid_bin_ns > 16'000'000) return "estimator.aid_bin_ns: must be in [0.1 ms, 16 ms]";
  if (fails_non_negative<S>(e.calibration_s)) return "estimator.calibration_s: must be >= 0";
  if (fails_positive<S>(e.rest_rate)) return "estimator.rest_rate: must be positive";
  if (fails_non_negative<S>(e.levelling_s)) return "estimator.levelling_s: must be >= 0";
  if (bad(e.levelling_crossover_hz) || e.levelling_crossover_hz < e.crossover_hz ||
      e.levelling_crossover_hz > c.rate_hz / S(20))
    return "estimator.levelling_crossover_hz: must be in [crossover_hz, rate_hz / 20]";
  if (fails_positive<S>(e.base_accel_filter_hz))
    return "estimator.base_accel_filter_hz: must be positive";
  if (fails_positive<S>(e.base_angular_accel_filter_hz))
    return "estimator.base_angular_accel_filter_hz: must be positive";
  if (fails_non_negative<S>(e.base_rate_filter_hz))
    return "estimator.base_rate_filter_hz: must be >= 0";
  // The lever arm's acceleration is recorded this late beside the specific force, and an aid
  // waits for it: the 256 ms record must still hold the window (up to 0.1 s) by then.
  if (!(differentiator_lag<S>(e) <= S(0.1)))
    return "estimator.base_rate_filter_hz: the differentiators' delay must be at most 0.1 s (docs/tuning.md)";
  if (fails_positive<S>(e.gravity)) return "estimator.gravity: must be positive";
  if (fails_non_negative<S>(e.accel_bias_sigma) || e.accel_bias_sigma > S(10))
    return "estimator.accel_bias_sigma: must be in [0, 10] m/s^2";
  if (fails_non_negative<S>(e.accel_bias_walk) || e.accel_bias_walk > S(1))
    return "estimator.accel_bias_walk: must be in [0, 1] m/s^2/sqrt(s)";
  if (fails_positive<S>(e.vehicle_accel_density) || fails_positive<S>(e.autopilot_accel_density) ||
      fails_positive<S>(e.levelling_accel_density))
    return "estimator.vehicle_accel_density, autopilot_accel_density, levelling_accel_density: must be positive";
  if (fails_non_negative<S>(c.bias_probe_angle) || c.bias_probe_angle > S(2.1))
    return "bias_probe_angle: must be in [0, 120 deg]";
  if (e.imu_latency_ns < 0 || e.imu_latency_ns > 100'000'000) return "estimator.imu_latency: must be in [0, 100 ms]";
  const SetpointConfig<S>& s = c.setpoint;
  if (fails_positive<S>(s.max_rate)) return "setpoint.max_rate: must be positive";
  if (fails_positive<S>(s.max_acceleration)) return "setpoint.max_acceleration: must be positive";
  if (fails_non_negative<S>(s.follow_deadband)) return "setpoint.follow_deadband: must be >= 0";
  if (fails_non_negative<S>(s.follow_time_constant))
    return "setpoint.follow_time_constant: must be >= 0";
  if (fails_non_negative<S>(s.fpv_time_constant)) return "setpoint.fpv_time_constant: must be >= 0";
  if (fails_positive<S>(s.command_rate_limit)) return "setpoint.command_rate_limit: must be positive";
  const SupervisorConfig<S>& v = c.supervisor;
  if (v.imu_timeout_ns <= 0) return "supervisor.imu_timeout: must be positive";
  if (v.joint_timeout_ns <= 0) return "supervisor.joint_timeout: must be positive";
  if (v.runaway_time_ns <= 0) return "supervisor.runaway_time: must be positive";
  if (v.recovery_ns < 0) return "supervisor.recovery_time: must be >= 0";
  if (fails_positive<S>(v.runaway_error)) return "supervisor.runaway_error: must be positive";
  // A sample is at least imu_latency and a tick old: the latency compensation's record (31 tick
  // intervals) must reach that with a tick to spare (older ones, after a gap, are predicted over
  // the record only).
  if (e.latency_compensation &&
      hal::nanoseconds<S>(e.imu_latency_ns) * S(1e-9) > S(kCommandHistoryTicks - 3) / c.rate_hz)
    return "estimator.imu_latency: above the latency compensation's 29 ticks";
  return nullptr;
}

}  // namespace gimbal::control
