// Supervisor: watches every input and output of the tick and moves the lifecycle to fault,
// with a named reason, on the tick a condition is seen; and back when it has cleared.
#pragma once

#include "config.hpp"
#include "hal/types.hpp"

#include <cmath>

namespace gimbal::control {

enum class FaultReason : std::uint8_t {
  none = 0,
  imu_timeout,        ///< no IMU sample for longer than supervisor.imu_timeout
  joint_timeout,      ///< a drive has not replied for longer than supervisor.joint_timeout
  motor_fault,        ///< a drive reports a fault
  non_finite_input,   ///< NaN or inf in an IMU sample or a joint state
  joint_limit,        ///< a joint beyond the model's limits (plus margin)
  runaway,            ///< pointing error above supervisor.runaway_error for supervisor.runaway_time, or joint overspeed
  over_temperature,   ///< a drive hotter than supervisor.max_temperature
  non_finite_output,  ///< the loop computed a NaN or inf torque (never applied)
  enable_failed,      ///< a drive refused to enable
};

inline const char* to_string(FaultReason r) {
  switch (r) {
    case FaultReason::none: return "none";
    case FaultReason::imu_timeout: return "imu_timeout";
    case FaultReason::joint_timeout: return "joint_timeout";
    case FaultReason::motor_fault: return "motor_fault";
    case FaultReason::non_finite_input: return "non_finite_input";
    case FaultReason::joint_limit: return "joint_limit";
    case FaultReason::runaway: return "runaway";
    case FaultReason::over_temperature: return "over_temperature";
    case FaultReason::non_finite_output: return "non_finite_output";
    case FaultReason::enable_failed: return "enable_failed";
  }
  return "unknown";
}

inline const char* to_string(hal::Lifecycle s) {
  switch (s) {
    case hal::Lifecycle::inactive: return "inactive";
    case hal::Lifecycle::active: return "active";
    case hal::Lifecycle::fault: return "fault";
  }
  return "unknown";
}

template <typename S> inline bool finite(S x) { return std::isfinite(x); }
/// Whether every value is finite: x - x is 0 for a finite x and NaN for inf or NaN, and a NaN
/// survives the sum (one comparison instead of one per value: the MCU's tick checks 14 each time).
template <typename S, typename... T> inline bool all_finite(S x, T... xs) {
  return ((x - x) + ... + (xs - xs)) == S(0);
}

template <typename S, int N> class Supervisor {
 public:
  [[gnu::cold]] void configure(const SupervisorConfig<S>& c, const Model<S, N>& model) {
    config_ = c;
    lower_ = model.lower;
    upper_ = model.upper;
    velocity_limit_ = model.velocity_limit;
    runaway_since_ = -1;
    last_imu_ns_ = -1;
  }

  /// The first condition that holds now, or none. pointing_angle: |e_R| of the previous tick (estimated) [rad].
  FaultReason check(hal::TimeNs now, const hal::ImuSample<S>& imu, bool imu_new, const hal::JointStates<S, N>& joints,
                    S pointing_angle, bool active) {
    if (imu_new) {
      if (!all_finite(imu.gyro.x(), imu.gyro.y(), imu.gyro.z(), imu.accel.x(), imu.accel.y(), imu.accel.z()))
        return FaultReason::non_finite_input;
      // A sample refreshes the watchdog only if it is newer than the last one and not from
      // the future (stale or garbage timestamps do not keep a dead IMU alive).
      if (imu.valid && imu.timestamp_ns > last_imu_ns_ && imu.timestamp_ns <= now + config_.imu_timeout_ns)
        last_imu_ns_ = imu.timestamp_ns;
    }
    if (last_imu_ns_ < 0) last_imu_ns_ = now;  // the timeout runs from the first tick
    if (now - last_imu_ns_ > config_.imu_timeout_ns) return FaultReason::imu_timeout;
    for (int i = 0; i < N; ++i) {
      const hal::JointState<S>& j = joints[std::size_t(i)];
      if (!all_finite(j.position, j.velocity, j.torque, j.temperature)) return FaultReason::non_finite_input;
    }
    for (int i = 0; i < N; ++i) {
      const hal::JointState<S>& j = joints[std::size_t(i)];
      if (!j.valid || now - j.timestamp_ns > config_.joint_timeout_ns) return FaultReason::joint_timeout;
      if (j.fault != hal::DriveFault::none) return FaultReason::motor_fault;
      if (j.temperature > config_.max_temperature) return FaultReason::over_temperature;
      if (j.position < lower_(i) - config_.limit_margin || j.position > upper_(i) + config_.limit_margin)
        return FaultReason::joint_limit;
      if (std::abs(j.velocity) > config_.runaway_velocity_factor * velocity_limit_(i)) return FaultReason::runaway;
    }
    if (active && pointing_angle > config_.runaway_error) {
      if (runaway_since_ < 0) runaway_since_ = now;
      if (now - runaway_since_ >= config_.runaway_time_ns) return FaultReason::runaway;
    } else {
      runaway_since_ = -1;
    }
    return FaultReason::none;
  }

  void reset_runaway() { runaway_since_ = -1; }

 private:
  SupervisorConfig<S> config_{};
  VecN<S, N> lower_, upper_, velocity_limit_;
  hal::TimeNs runaway_since_ = -1, last_imu_ns_ = -1;
};

}  // namespace gimbal::control
