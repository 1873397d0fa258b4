// What every emulated CAN device shares: the joint <-> motor mapping of hal/can_config.hpp, the
// motor state a device reads from the plant, the emulator-side options that are no part of the
// firmware's configuration (CAN timeout, current limit, ...), and the per-device counters.
// Freestanding and allocation-free: fixed size, no heap, no exceptions. docs/emulation.md says
// what the emulators model and what they do not.
#pragma once

#include "hal/can_bus.hpp"
#include "hal/can_config.hpp"
#include "hal/protocols/reject.hpp"

#include <cmath>
#include <cstdint>

namespace gimbal::sim::emulated {

/// The mapping of hal::can::JointDriveConfig, both ways:
/// joint angle = direction (motor angle - zero_offset) / gear_ratio,
/// motor torque = joint torque direction / gear_ratio.
/// The emulators turn the plant's joint state into motor quantities (motor_*) and the motor's
/// torque back into a joint torque (joint_torque); a firmware backend does the reverse.
template <typename S> struct JointMapping {
  S direction = S(1);
  S zero_offset = S(0);
  S gear_ratio = S(1);

  static JointMapping of(const hal::can::JointDriveConfig<S>& c) { return {c.direction, c.zero_offset, c.gear_ratio}; }

  S motor_position(S joint_position) const { return zero_offset + direction * gear_ratio * joint_position; }
  S motor_velocity(S joint_velocity) const { return direction * gear_ratio * joint_velocity; }
  S motor_torque(S joint_torque) const { return joint_torque * direction / gear_ratio; }
  /// Inverse of the above (direction is +-1, so 1 / direction = direction).
  S joint_position(S motor_position) const { return direction * (motor_position - zero_offset) / gear_ratio; }
  S joint_velocity(S motor_velocity) const { return direction * motor_velocity / gear_ratio; }
  S joint_torque(S motor_torque) const { return motor_torque * direction * gear_ratio; }
};

/// What a device's own sensors report, on the motor side (mapping applied), at one instant.
template <typename S> struct MotorState {
  S position = S(0);     ///< motor angle [rad], zero_offset included (multi-turn, not wrapped)
  S velocity = S(0);     ///< [rad/s]
  S torque = S(0);       ///< torque the motor produces [N m] (the plant's, after its lag)
  S temperature = S(0);  ///< [deg C]
  std::uint32_t plant_fault = 0;  ///< the plant's scheduled motor_error code at this instant, 0 when none
};

/// Emulator-side behaviour that is not part of the firmware's configuration.
template <typename S> struct DeviceOptions {
  /// No valid frame on the device's IDs for this long: the driver zeroes its torque (as the
  /// real drivers' CAN timeout / watchdog). 0 disables it. Damiao then reports error nibble
  /// 0xD (communication lost); an ODrive in CLOSED_LOOP trips `odrive_watchdog_error` and goes IDLE.
  hal::TimeNs can_timeout_ns = 100'000'000;
  /// Motor-side encoder counts per turn applied to the position the device reads (the PD law
  /// of an MIT motor and every reply); 0: exact (only the protocol's own quantisation).
  std::uint32_t motor_encoder_counts = 0;
  /// Ben Katz replies: send the 7-byte form with this bus-voltage byte (as sent; the scale is
  /// firmware-specific); < 0: the 6-byte form.
  int ben_katz_vbus_raw = 24;
  /// CubeMars replies: the 8-byte form (temperature, error) when true, else 6 bytes.
  bool cubemars_long_reply = true;
  /// GM6020: |phase current| limit [A] of both modes; <= 0: 16384 counts of the current scale.
  S gm6020_current_limit = S(0);
  /// GM6020 feedback period [ns] (1 kHz).
  hal::TimeNs gm6020_feedback_period_ns = 1'000'000;
  /// ODrive cyclic messages [ns]: heartbeat and encoder estimates. 0 (the default): the joint
  /// configuration's odrive_heartbeat_rate_hz / odrive_encoder_rate_hz, as an ODrive set up
  /// the way gimbal.toml says (heartbeat_msg_rate_ms, encoder_msg_rate_ms); < 0 disables one.
  hal::TimeNs odrive_heartbeat_period_ns = 0;
  hal::TimeNs odrive_encoder_period_ns = 0;
  /// ODrive axis error bit set when the CAN watchdog expires (firmware 0.6 ODriveError
  /// WATCHDOG_TIMER_EXPIRED; unverified, so configuration).
  std::uint32_t odrive_watchdog_error = 0x01000000u;
};

/// What one device counted. rx counts frames addressed to it (by ID): `accepted` and, per
/// reason, the refused ones (wrong DLC, remote frames, out-of-range values, ...).
struct DeviceCounters {
  protocols::RejectCounters rx{};
  std::uint32_t tx_frames = 0;   ///< frames the bus took
  std::uint32_t tx_failed = 0;   ///< frames the bus refused (queue full, bus-off, down)
  std::uint32_t ignored = 0;     ///< well-formed frames it ignores by design (e.g. torque in IDLE)
  std::uint32_t timeouts = 0;    ///< CAN timeouts (entries into the timed-out state)
};

/// Sends f on bus and counts the outcome.
inline void send_counted(hal::CanBus& bus, const hal::CanFrame& f, DeviceCounters& c) {
  if (bus.send(f) == hal::BusStatus::ok)
    hal::count_up(c.tx_frames);
  else
    hal::count_up(c.tx_failed);
}

/// Rounds a motor angle to the encoder's counts (counts = 0: unchanged).
template <typename S> S quantise_angle(S angle, std::uint32_t counts) {
  if (counts == 0) return angle;
  const double lsb = 6.283185307179586476925 / double(counts);
  return S(std::nearbyint(double(angle) / lsb) * lsb);
}

template <typename S> constexpr S clamp_abs(S x, S limit) { return x > limit ? limit : (x < -limit ? -limit : x); }

/// The earlier of two event times, where a negative one means "none".
constexpr hal::TimeNs earliest(hal::TimeNs a, hal::TimeNs b) { return a < 0 ? b : (b < 0 ? a : (a < b ? a : b)); }

/// A periodic schedule: due at first, first + period, ... (period <= 0: never).
struct Schedule {
  hal::TimeNs period_ns = 0;
  hal::TimeNs next_ns = 0;

  void start(hal::TimeNs now, hal::TimeNs period) {
    period_ns = period;
    next_ns = now + period;
  }
  /// The next due time, -1 when disabled.
  hal::TimeNs next() const { return period_ns > 0 ? next_ns : -1; }
  /// True (and advances to the next due time) when due at now. A caller that fell behind by
  /// several periods is served once and resynchronised, not flooded.
  bool due(hal::TimeNs now) {
    if (period_ns <= 0 || now < next_ns) return false;
    next_ns += period_ns;
    if (next_ns <= now) next_ns = now + period_ns - (now - next_ns) % period_ns;
    return true;
  }
};

}  // namespace gimbal::sim::emulated
