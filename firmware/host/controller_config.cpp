#include "host/controller_config.hpp"

#include "host/toml_reader.hpp"

#include <optional>

namespace gimbal::host {

namespace {
constexpr double kHuge = 1e12;
}

PerJoint read_per_joint(toml_read::Reader& r, const std::string& key, const PerJoint& def, double lo, double hi,
                        bool lo_open) {
  const toml::node* n = r.take(key);
  if (n == nullptr) return def;
  PerJoint p;
  if (n->is_array()) {
    if (n->as_array()->empty()) {
      r.error(n, key, "must be a number or an array with one number per joint");
      return def;
    }
    const std::optional<std::vector<double>> values = r.number_list(key, lo, hi, lo_open);
    if (!values) return def;
    p.values = *values;
  } else {
    p.values.push_back(r.number(key, def.values.empty() ? 0 : def.values[0], lo, hi, lo_open));
  }
  return p;
}

void read_controller_settings(toml_read::Reader& t, ControllerSettings& s) {
  s.rate_law = t.choice("rate_law", s.rate_law, {"computed_torque", "pid_only"});
  s.pose_law = t.choice("pose_law", s.pose_law, {"tool", "spatial"});
  s.rate_natural_frequency_hz = t.number("rate_natural_frequency_hz", s.rate_natural_frequency_hz, 0, kHuge, true);
  s.rate_damping = t.number("rate_damping", s.rate_damping, 0, 5, true);
  s.pose_bandwidth_hz = t.number("pose_bandwidth_hz", s.pose_bandwidth_hz, 0, kHuge, true);
  s.torque_limit = read_per_joint(t, "torque_limit", s.torque_limit, 0, kHuge, true);
  s.angular_accel_feedforward = t.boolean("angular_accel_feedforward", s.angular_accel_feedforward);
  s.friction_feedforward = t.boolean("friction_feedforward", s.friction_feedforward);
  s.fault_action = t.choice("fault_action", s.fault_action, {"torque_off", "hold"});
  s.auto_recover = t.boolean("auto_recover", s.auto_recover);
  s.recovery_time = t.number("recovery_time", s.recovery_time, 0, 1e4);
  s.imu_timeout = t.number("imu_timeout", s.imu_timeout, 0, 10, true);
  s.joint_timeout = t.number("joint_timeout", s.joint_timeout, 0, 10, true);
  s.runaway_error_deg = t.number("runaway_error_deg", s.runaway_error_deg, 0, 180, true);
  s.runaway_time = t.number("runaway_time", s.runaway_time, 0, 1e4, true);
  s.bias_probe_deg = t.number("bias_probe_deg", s.bias_probe_deg, 0, 120);
  if (auto e = t.table("estimator")) {
    s.crossover_hz = e->number("crossover_hz", s.crossover_hz, 0, kHuge, true);
    s.bias_crossover_hz = e->number("bias_crossover_hz", s.bias_crossover_hz, 0, kHuge);
    s.accel_gate = e->number("accel_gate", s.accel_gate, 0, 10, true);
    s.rate_gate = e->number("rate_gate", s.rate_gate, 0, kHuge, true);
    s.calibration = e->number("calibration", s.calibration, 0, 1e4);
    s.levelling = e->number("levelling", s.levelling, 0, 1e4);
    s.levelling_crossover_hz = e->number("levelling_crossover_hz", s.levelling_crossover_hz, 0, kHuge, true);
    s.accel_bias_sigma = e->number("accel_bias_sigma", s.accel_bias_sigma, 0, 10);
    s.accel_bias_walk = e->number("accel_bias_walk", s.accel_bias_walk, 0, 1);
    s.vehicle_accel_density = e->number("vehicle_accel_density", s.vehicle_accel_density, 0, 100, true);
    s.autopilot_accel_density = e->number("autopilot_accel_density", s.autopilot_accel_density, 0, 100, true);
    s.levelling_accel_density = e->number("levelling_accel_density", s.levelling_accel_density, 0, 100, true);
    s.base_accel_filter_hz = e->number("base_accel_filter_hz", s.base_accel_filter_hz, 0, kHuge, true);
    s.base_angular_accel_filter_hz =
        e->number("base_angular_accel_filter_hz", s.base_angular_accel_filter_hz, 0, kHuge, true);
    s.base_rate_filter_hz = e->number("base_rate_filter_hz", s.base_rate_filter_hz, 0, kHuge);
    s.imu_latency = e->number("imu_latency", s.imu_latency, 0, 0.1);
    s.latency_compensation = e->boolean("latency_compensation", s.latency_compensation);
    e->finish();
  }
  if (auto sp = t.table("setpoint")) {
    s.max_rate_dps = sp->number("max_rate_dps", s.max_rate_dps, 0, kHuge, true);
    s.max_acceleration_dps2 = sp->number("max_acceleration_dps2", s.max_acceleration_dps2, 0, kHuge, true);
    s.follow_deadband_deg = sp->number("follow_deadband_deg", s.follow_deadband_deg, 0, 180);
    s.follow_time_constant = sp->number("follow_time_constant", s.follow_time_constant, 0, 1e4);
    s.fpv_time_constant = sp->number("fpv_time_constant", s.fpv_time_constant, 0, 1e4);
    sp->finish();
  }
}

}  // namespace gimbal::host
