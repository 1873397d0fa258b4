// Plain data the loop exchanges with the hardware: no OS types, fixed size.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cstdint>

namespace gimbal::hal {

template <typename S> using Vec3 = Eigen::Matrix<S, 3, 1>;
template <typename S, int N> using VecN = Eigen::Matrix<S, N, 1>;

/// Monotonic time in nanoseconds since an arbitrary epoch (the HAL clock's).
using TimeNs = std::int64_t;

/// A time difference in ns as the scalar S. A 64-bit integer becomes a float by a library call on
/// a 32-bit core (about 40 instructions, and 630 B of libgcc's soft-float adder it shares code
/// with); a difference within +-2.1 s fits 32 bits and converts in one instruction, with the same
/// value. A longer one converts there by its two 32-bit words (nanoseconds_by_words: one rounding
/// more in float; in double the same value below 2^53); a 64-bit core converts it itself.
template <typename S> [[gnu::cold, gnu::noinline]] S nanoseconds_by_words(TimeNs d) {
  return S(std::int32_t(d >> 32)) * S(4294967296.0) + S(std::uint32_t(std::uint64_t(d) & 0xffffffffu));
}
template <typename S> inline S nanoseconds(TimeNs d) {
  if (d > -2147483647 && d < 2147483647) return S(std::int32_t(d));
  if constexpr (sizeof(void*) >= 8) {
    return S(d);
  } else {
    return nanoseconds_by_words<S>(d);
  }
}
/// A time difference in seconds as the scalar S.
template <typename S> inline S seconds(TimeNs d) { return nanoseconds<S>(d) * S(1e-9); }

/// Lifecycle of the actuated system, with its physical meaning:
/// inactive: sensors are read, drives are disabled, no torque;
/// active: drives enabled, the loop's torque is applied;
/// fault: drives disabled (or holding, if so configured), the reason is held until cleared.
enum class Lifecycle : std::uint8_t { inactive = 0, active, fault };

/// One sample of the IMU on the tool (camera) frame {t}.
template <typename S> struct ImuSample {
  /// Body angular rate of {t}, in {t} [rad/s] (raw: bias included).
  Vec3<S> gyro = Vec3<S>::Zero();
  /// Specific force (acceleration minus gravity, what an accelerometer reads) in {t} [m/s^2].
  Vec3<S> accel = Vec3<S>::Zero();
  /// When the sample was taken, on the HAL clock [ns].
  TimeNs timestamp_ns = 0;
  /// False when the source has no sample yet or flags this one bad.
  bool valid = false;
};

/// Fault a joint drive reports (the drive's own error code is kept in JointState::fault_code).
enum class DriveFault : std::uint8_t {
  none = 0,
  over_temperature,
  over_current,
  over_voltage,
  under_voltage,
  encoder,
  communication,
  other,
};

/// State of one joint drive as last read.
template <typename S> struct JointState {
  S position = S(0);     ///< joint angle [rad], direction and zero offset applied
  S velocity = S(0);     ///< joint rate [rad/s]
  S torque = S(0);       ///< measured or estimated joint torque [N m]
  S temperature = S(0);  ///< winding or driver temperature [deg C]
  DriveFault fault = DriveFault::none;
  std::uint32_t fault_code = 0;  ///< the drive's raw error code, 0 when none
  TimeNs timestamp_ns = 0;       ///< when this state was received [ns]
  bool valid = false;            ///< false until the first reply
};

template <typename S, int N> using JointStates = std::array<JointState<S>, std::size_t(N)>;

/// Vehicle (autopilot) attitude when the autopilot sends it: base {0} orientation in the
/// world as a quaternion (w, x, y, z), optionally its body rate and acceleration.
template <typename S> struct VehicleState {
  Eigen::Matrix<S, 4, 1> quaternion_wxyz = Eigen::Matrix<S, 4, 1>(S(1), S(0), S(0), S(0));
  Vec3<S> rate = Vec3<S>::Zero();          ///< body rate of {0} in {0} [rad/s]
  Vec3<S> acceleration = Vec3<S>::Zero();  ///< acceleration of {0}'s origin in the world [m/s^2]
  bool has_rate = false;
  bool has_acceleration = false;
  TimeNs timestamp_ns = 0;
  bool valid = false;
};

}  // namespace gimbal::hal
