// The [controller] table shared by SIL scenarios (sim/sil/scenario.cpp) and gimbal.toml
// (can_config.cpp): one reader of its keys, one mapping to control::ControllerConfig.
// Human-facing units as written in the files (seconds, degrees, hertz); SI inside the config.
#pragma once

#include "control/config.hpp"

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace gimbal::host {

namespace toml_read {
class Reader;
}

/// A per-joint setting: one value for every joint or one per joint.
struct PerJoint {
  std::vector<double> values;  ///< size 1 (all joints) or N
  double at(std::size_t i) const { return values.size() == 1 ? values[0] : values.at(i); }
};

inline constexpr control::EstimatorConfig<double> kEstimatorDefaults{};

/// What a [controller] table says (with its [controller.estimator] and [controller.setpoint]
/// sub-tables), in the files' units. The defaults are the firmware's.
struct ControllerSettings {
  std::string rate_law = "computed_torque", pose_law = "tool";
  double rate_natural_frequency_hz = 30, rate_damping = 0.8, pose_bandwidth_hz = 6;
  PerJoint torque_limit{{1.5}};  ///< [N m]
  bool angular_accel_feedforward = true, friction_feedforward = true;
  std::string fault_action = "torque_off";
  bool auto_recover = false;
  double recovery_time = 0.5, imu_timeout = 0.005, joint_timeout = 0.005;  ///< [s]
  double runaway_error_deg = 20, runaway_time = 0.3;
  double bias_probe_deg = 60;
  // [controller.estimator]
  double crossover_hz = kEstimatorDefaults.crossover_hz, bias_crossover_hz = kEstimatorDefaults.bias_crossover_hz,
         accel_gate = kEstimatorDefaults.accel_gate, rate_gate = kEstimatorDefaults.rate_gate,
         calibration = kEstimatorDefaults.calibration_s, levelling = kEstimatorDefaults.levelling_s,
         levelling_crossover_hz = kEstimatorDefaults.levelling_crossover_hz;
  double accel_bias_sigma = kEstimatorDefaults.accel_bias_sigma, accel_bias_walk = kEstimatorDefaults.accel_bias_walk,
         vehicle_accel_density = kEstimatorDefaults.vehicle_accel_density,
         autopilot_accel_density = kEstimatorDefaults.autopilot_accel_density,
         levelling_accel_density = kEstimatorDefaults.levelling_accel_density;
  double base_accel_filter_hz = kEstimatorDefaults.base_accel_filter_hz,
         base_angular_accel_filter_hz = kEstimatorDefaults.base_angular_accel_filter_hz,
         base_rate_filter_hz = kEstimatorDefaults.base_rate_filter_hz;
  double imu_latency = 0;  ///< [s]
  bool latency_compensation = kEstimatorDefaults.latency_compensation;
  // [controller.setpoint]
  double max_rate_dps = 170, max_acceleration_dps2 = 1700, follow_deadband_deg = 2, follow_time_constant = 0.5,
         fpv_time_constant = 0.15;
};

/// A per-joint key: one number, or an array with one number per joint, each in [lo, hi]
/// (lo_open: lo excluded). def when absent.
PerJoint read_per_joint(toml_read::Reader& r, const std::string& key, const PerJoint& def, double lo, double hi,
                        bool lo_open = false);

/// Reads every [controller] key of table t into s (absent keys keep s's values); the
/// sub-tables estimator and setpoint are read and finished here (unknown keys there are
/// errors). The caller finishes t itself, after reading its own extra keys, if any.
void read_controller_settings(toml_read::Reader& t, ControllerSettings& s);

/// The controller's configuration at rate_hz from s, in scalar S (double on the host, float
/// as the MCU runs it). torque_limit must have 1 or N values; validity of the result is
/// control::validate's to say.
template <int N, typename S = double>
control::ControllerConfig<S, N> to_controller_config(const ControllerSettings& s, double rate_hz) {
  constexpr double kDeg = 0.017453292519943295;
  control::ControllerConfig<S, N> cc;
  cc.rate_hz = S(rate_hz);
  cc.rate_law = s.rate_law == "pid_only" ? control::RateLaw::pid_only : control::RateLaw::computed_torque;
  cc.tuning.rate_natural_frequency_hz = S(s.rate_natural_frequency_hz);
  cc.tuning.rate_damping = S(s.rate_damping);
  cc.tuning.pose_bandwidth_hz = S(s.pose_bandwidth_hz);
  cc.pose_law = s.pose_law == "spatial" ? control::PoseLaw::spatial : control::PoseLaw::tool;
  for (int i = 0; i < N; ++i) cc.torque_limit(i) = S(s.torque_limit.at(std::size_t(i)));
  cc.angular_accel_feedforward = s.angular_accel_feedforward;
  cc.friction_feedforward = s.friction_feedforward;
  cc.estimator.crossover_hz = S(s.crossover_hz);
  cc.estimator.bias_crossover_hz = S(s.bias_crossover_hz);
  cc.estimator.accel_gate = S(s.accel_gate);
  cc.estimator.rate_gate = S(s.rate_gate);
  cc.estimator.calibration_s = S(s.calibration);
  cc.estimator.levelling_s = S(s.levelling);
  cc.estimator.levelling_crossover_hz = S(s.levelling_crossover_hz);
  cc.estimator.accel_bias_sigma = S(s.accel_bias_sigma);
  cc.estimator.accel_bias_walk = S(s.accel_bias_walk);
  cc.estimator.vehicle_accel_density = S(s.vehicle_accel_density);
  cc.estimator.autopilot_accel_density = S(s.autopilot_accel_density);
  cc.estimator.levelling_accel_density = S(s.levelling_accel_density);
  cc.bias_probe_angle = S(s.bias_probe_deg * kDeg);
  cc.estimator.base_accel_filter_hz = S(s.base_accel_filter_hz);
  cc.estimator.base_angular_accel_filter_hz = S(s.base_angular_accel_filter_hz);
  cc.estimator.base_rate_filter_hz = S(s.base_rate_filter_hz);
  cc.estimator.imu_latency_ns = std::int64_t(s.imu_latency * 1e9 + 0.5);
  cc.estimator.latency_compensation = s.latency_compensation;
  cc.setpoint.max_rate = S(s.max_rate_dps * kDeg);
  cc.setpoint.max_acceleration = S(s.max_acceleration_dps2 * kDeg);
  cc.setpoint.follow_deadband = S(s.follow_deadband_deg * kDeg);
  cc.setpoint.follow_time_constant = S(s.follow_time_constant);
  cc.setpoint.fpv_time_constant = S(s.fpv_time_constant);
  cc.supervisor.action = s.fault_action == "hold" ? control::FaultAction::hold : control::FaultAction::torque_off;
  cc.supervisor.auto_recover = s.auto_recover;
  cc.supervisor.recovery_ns = std::int64_t(s.recovery_time * 1e9);
  cc.supervisor.imu_timeout_ns = std::int64_t(s.imu_timeout * 1e9);
  cc.supervisor.joint_timeout_ns = std::int64_t(s.joint_timeout * 1e9);
  cc.supervisor.runaway_error = S(s.runaway_error_deg * kDeg);
  cc.supervisor.runaway_time_ns = std::int64_t(s.runaway_time * 1e9);
  return cc;
}

}  // namespace gimbal::host
