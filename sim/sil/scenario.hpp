// A SIL scenario: the model, rates, controller settings, vehicle motion, sensors, motors,
// model mismatch, commands and faults over time, the seed, and what the run should achieve.
// Read from TOML (docs/scenarios.md); every bad key is reported with the file, the line and why.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "control/config.hpp"
#include "host/controller_config.hpp"

namespace gimbal::sil {

using host::kEstimatorDefaults;

/// A scenario file that cannot be used: what() is "FILE:LINE: key: reason".
class ScenarioError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A per-joint setting: one value for every joint or one per joint.
using PerJoint = host::PerJoint;

struct ManeuverSpec {
  std::string kind;  ///< yaw_rate_step, roll_swing, pitch_swing, linear_acceleration
  double start = 0, duration = 0, ramp = 0.2;
  double amplitude = 0;  ///< deg/s (yaw_rate_step), deg (swings), m/s^2 (linear_acceleration)
  double frequency_hz = 0;
  std::array<double, 3> direction{1, 0, 0};
};

struct CommandSpec {
  double at = 0;
  std::string action = "mode";  ///< mode, clear_fault, start, stop
  std::string mode = "lock";    ///< lock, follow, fpv, rate, angle, recenter
  double pan_dps = 0, tilt_dps = 0, roll_dps = 0;
  std::optional<std::array<double, 4>> quaternion_wxyz;
  std::optional<std::array<double, 3>> attitude_deg;  ///< roll, pitch, yaw (interface only)
  std::string frame = "world";
  bool follow_pitch = false;
  std::string after = "lock";
  int line = 0;  ///< where in the file (for messages)
};

struct FaultSpec {
  std::string kind;  ///< imu_stop, joint_stop, motor_error
  int joint = 1;     ///< 1-based, as people count joints
  double start = 0, end = 0;
  std::uint32_t code = 1;
};

struct Expectations {
  std::optional<double> peak_error_deg, rms_error_deg, p99_error_deg;
  std::optional<std::vector<std::string>> faults;  ///< reasons that must occur (and no others)
  std::optional<std::string> final_state;
};

struct Scenario : host::ControllerSettings {
  std::string file;  ///< where it was read from
  std::string name;
  std::string model;  ///< URDF path, resolved against the scenario's directory
  int model_line = 0;  ///< where `model` is in the file (0: not from a file), for messages
  std::string tool;
  double duration = 10;  ///< scored run [s]
  double startup = 8.0;  ///< at rest before the run: calibration, activation, levelling, spin-up [s]
  std::uint64_t seed = 1;
  std::array<double, 3> initial_joints_deg{0, 0, 0};  ///< start of the rest-pose search

  double control_hz = 1000, plant_hz = 4000;

  // [controller], [controller.estimator], [controller.setpoint]: the base class
  // (host::ControllerSettings, read by host::read_controller_settings, shared with gimbal.toml).

  // [mismatch]
  double mismatch_inertia = 0.2, mismatch_mass = 0, mismatch_com = 0;

  // [base]
  std::array<double, 3> attitude_deg{0, 0, 0};  ///< roll, pitch, yaw of the vehicle at rest
  double spinup = 0.5;                          ///< vibration and gusts ramp in over this, ending at startup
  std::array<double, 3> vibration_angular_rms_dps{0, 0, 0}, vibration_linear_rms{0, 0, 0};
  std::array<double, 2> vibration_band_hz{80, 200};
  int vibration_tones = 24;
  std::array<double, 3> gust_angle_rms_deg{0, 0, 0}, gust_linear_rms{0, 0, 0};
  std::array<double, 2> gust_band_hz{0.2, 3};
  std::vector<ManeuverSpec> maneuvers;

  // [imu]
  double imu_rate_hz = 1000, imu_latency_ms = 0;
  double gyro_noise_density_dps = 0.0028, gyro_bias_sigma_dps = 0.5, gyro_bias_walk_dps = 0;
  double accel_noise_density_ug = 70, accel_bias_sigma = 0.02;
  bool quantise = true;
  // [encoder]
  std::uint32_t counts_per_rev = 16384;
  std::string encoder_velocity = "difference";
  // [motor]
  PerJoint motor_torque_limit{{0}}, motor_bandwidth_hz{{0}}, motor_viscous{{0}}, motor_coulomb{{0}},
      motor_cogging{{0}};
  int cogging_cycles = 42;

  // [autopilot]: the flight controller's view of the vehicle, sent to the gimbal (MAVLink or
  // DroneCAN in the field): its acceleration lets the estimator discount turns and gusts.
  bool autopilot = false;
  double autopilot_rate_hz = 50, autopilot_latency_ms = 20;
  double autopilot_acceleration_noise = 0.05;  ///< rms per axis [m/s^2]
  bool autopilot_rate = false;                 ///< send the body rate too (latency makes our own eq-102 estimate better)
  double autopilot_rate_noise_dps = 0.1;

  std::vector<CommandSpec> commands;
  std::vector<FaultSpec> faults;
  double settle_tolerance_deg = 0.2;
  Expectations expect;
};

/// Reads and checks a scenario file. Throws ScenarioError naming the file, line, key and reason.
Scenario load_scenario(const std::string& path);
/// The same from TOML text (file is used in messages and to resolve the model path).
Scenario parse_scenario(const std::string& text, const std::string& file);

/// What a valid scenario still gets wrong for a real gimbal, one line each (`gimbal sim` prints
/// them as warnings): rotor vibration above the IMU's Nyquist frequency, which the plant's IMU
/// (it samples the rate, docs/plant.md) aliases into the attitude.
std::vector<std::string> scenario_warnings(const Scenario& sc);

/// The same for a run over CAN (`gimbal sim --can-config`) whose IMU is a DroneCAN node publishing
/// RawIMU at raw_imu_rate_hz: a sensor (the scenario's imu.rate_hz) slower than twice that rate.
/// Each RawIMU then carries one or two sensor samples, the newest up to a sample period old
/// (docs/performance.md: a 333 Hz sensor behind a 333 Hz RawIMU rang at a 333 Hz loop, 6.5 deg on a
/// still vehicle; 500 Hz held 0.032 deg, 1 kHz 0.027, since session 20).
std::vector<std::string> can_warnings(const Scenario& sc, double raw_imu_rate_hz);

}  // namespace gimbal::sil
