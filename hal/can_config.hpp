// What a CAN-wired gimbal is made of, as plain data: the bus, the driver of each joint with its
// IDs, ranges, direction, zero offset and motor constants, the DroneCAN IMU, and the DroneCAN
// command input. Freestanding: the host fills it from gimbal.toml (firmware/host/can_config),
// an MCU build gets it as a generated constant. The CAN-backed drives and IMU (hal/drives/) and
// the emulated devices (sim/emulated/) both read it.
#pragma once

#include "protocols/mit.hpp"

#include <array>
#include <cstddef>
#include <cstdint>

namespace gimbal::hal::can {

/// Which protocol drives a joint.
enum class DriverType : std::uint8_t { mit = 0, gm6020, odrive };

constexpr const char* driver_type_name(DriverType t) {
  switch (t) {
    case DriverType::mit: return "mit";
    case DriverType::gm6020: return "gm6020";
    case DriverType::odrive: return "odrive";
  }
  return "?";
}

/// How a GM6020 is commanded: the voltage group (0x1FF/0x2FF) or, on firmware with the current
/// loop, the current group (0x1FE/0x2FE).
enum class Gm6020Mode : std::uint8_t { voltage = 0, current };

/// The drive of one joint. Joint angle = direction * (motor angle - zero_offset) / gear_ratio,
/// motor torque = joint torque * direction / gear_ratio.
template <typename S> struct JointDriveConfig {
  DriverType type = DriverType::mit;

  // --- MIT mode ---
  std::uint16_t mit_id = 1;         ///< the motor's CAN ID (commands go to it), 1..0x7FF
  std::uint16_t mit_master_id = 0;  ///< the ID its replies come on (Ben Katz: 0; Damiao MasterID)
  protocols::mit::Variant mit_variant = protocols::mit::Variant::ben_katz;
  protocols::mit::Limits<S> mit_limits = protocols::mit::dm4310_24v<S>();

  // --- GM6020 ---
  std::uint8_t gm6020_id = 1;  ///< 1..7: feedback on 0x204 + id, command slot in its group
  Gm6020Mode gm6020_mode = Gm6020Mode::voltage;
  S gm6020_volts_per_count = S(24) / S(30000);  ///< voltage group scale [V per count]
  S gm6020_amps_per_count = S(3) / S(16384);    ///< current group scale [A per count]
  S resistance = S(1.8);                        ///< phase resistance [ohm] (voltage mode)
  S back_emf = S(0.741);                        ///< back-EMF constant [V s/rad] (voltage mode)

  // --- ODrive CANSimple ---
  std::uint8_t odrive_node = 0;  ///< 0..63
  /// Period of the RTR requests for Get_Encoder_Estimates [ns]; 0: the ODrive sends them
  /// cyclically (its default, 10 ms) and nothing is requested.
  std::int64_t odrive_request_interval_ns = 0;
  double odrive_encoder_rate_hz = 1000;  ///< cyclic Get_Encoder_Estimates rate (ODrive default 100)
  double odrive_heartbeat_rate_hz = 10;  ///< cyclic Heartbeat rate (ODrive default 10)

  // --- every driver ---
  S direction = S(1);        ///< +1 or -1: sign of the joint angle against the motor's
  S zero_offset = S(0);      ///< motor angle at joint angle 0 [rad]
  S gear_ratio = S(1);       ///< motor turns per joint turn
  S torque_constant = S(0.741);  ///< [N m/A]: torque to current (GM6020, ODrive reports current)
  S max_torque = S(1);       ///< joint torque command limit [N m]
  std::int64_t timeout_ns = 20'000'000;  ///< no reply for this long: the joint's state is invalid

  /// The same drive in scalar T (the host loads double, the MCU runs float). Every field.
  template <typename T> JointDriveConfig<T> cast() const {
    JointDriveConfig<T> o;
    o.type = type;
    o.mit_id = mit_id;
    o.mit_master_id = mit_master_id;
    o.mit_variant = mit_variant;
    o.mit_limits = {T(mit_limits.p_max), T(mit_limits.v_max), T(mit_limits.t_max), T(mit_limits.kp_max),
                    T(mit_limits.kd_max)};
    o.gm6020_id = gm6020_id;
    o.gm6020_mode = gm6020_mode;
    o.gm6020_volts_per_count = T(gm6020_volts_per_count);
    o.gm6020_amps_per_count = T(gm6020_amps_per_count);
    o.resistance = T(resistance);
    o.back_emf = T(back_emf);
    o.odrive_node = odrive_node;
    o.odrive_request_interval_ns = odrive_request_interval_ns;
    o.odrive_encoder_rate_hz = odrive_encoder_rate_hz;
    o.odrive_heartbeat_rate_hz = odrive_heartbeat_rate_hz;
    o.direction = T(direction);
    o.zero_offset = T(zero_offset);
    o.gear_ratio = T(gear_ratio);
    o.torque_constant = T(torque_constant);
    o.max_torque = T(max_torque);
    o.timeout_ns = timeout_ns;
    return o;
  }
};

/// A DroneCAN RawIMU source on the bus, on the tool (camera) frame {t}.
template <typename S> struct ImuConfig {
  bool enabled = true;        ///< false: no DroneCAN IMU on this bus (gimbal.toml without [imu]; e.g. an on-board IMU)
  std::uint8_t node_id = 10;  ///< the IMU node's DroneCAN ID, 1..127
  /// Rotation from the IMU's axes to {t} (row-major 3x3): sample in {t} = R * sample in IMU axes.
  std::array<S, 9> rotation{S(1), S(0), S(0), S(0), S(1), S(0), S(0), S(0), S(1)};
  std::int64_t timeout_ns = 20'000'000;  ///< no complete RawIMU for this long: invalid
  double rate_hz = 1000;                 ///< RawIMU publication rate of the node (bus load, timeout check)
  std::uint8_t covariance_len = 0;       ///< covariance items it sends, 0..36 (bus load)
  bool fd = false;                       ///< it publishes in CAN FD frames (needs BusConfig::fd)

  /// The same IMU in scalar T. Every field.
  template <typename T> ImuConfig<T> cast() const {
    ImuConfig<T> o;
    o.enabled = enabled;
    o.node_id = node_id;
    for (std::size_t k = 0; k < rotation.size(); ++k) o.rotation[k] = T(rotation[k]);
    o.timeout_ns = timeout_ns;
    o.rate_hz = rate_hz;
    o.covariance_len = covariance_len;
    o.fd = fd;
    return o;
  }
};

/// DroneCAN commands from the autopilot (uavcan.equipment.camera_gimbal.AngularCommand).
/// The axes that AngularCommand and Status quaternions are given in (docs/drives.md, "Command
/// input"). The loop itself works in its own (flu) axes; the command input converts at the bus.
enum class CommandFrame : std::uint8_t {
  /// DroneCAN's convention (specification, "Coordinate frames and rotation representation"):
  /// body and camera x forward, y right, z down; world north, east, down. What PX4 sends.
  frd,
  /// The loop's own (REP 103): body and camera x forward, y left, z up; world z up.
  flu,
};

struct CommandInputConfig {
  bool enabled = false;
  CommandFrame frame = CommandFrame::frd;  ///< the axes of the quaternions on the bus
  std::uint8_t gimbal_id = 0;         ///< the gimbal_id this gimbal answers to
  std::array<std::uint8_t, 8> sources{};  ///< accepted source node IDs (first `source_count`)
  std::size_t source_count = 0;
  std::int64_t min_interval_ns = 10'000'000;  ///< commands closer together are dropped (rate limit)
  /// ANGULAR_VELOCITY mode: a rate is held this long after the last command that set it, then
  /// zeroed (the camera stops, in rate mode) [ns].
  std::int64_t rate_timeout_ns = 500'000'000;
  /// Period of our uavcan.equipment.camera_gimbal.Status [ns] (0: not sent). Sent only when
  /// `enabled`.
  std::int64_t status_interval_ns = 100'000'000;
};

/// The bus itself.
struct BusConfig {
  std::array<char, 16> interface{'c', 'a', 'n', '0'};  ///< SocketCAN interface name, NUL-terminated
  std::uint32_t bitrate = 1'000'000;                   ///< nominal (arbitration) bit rate [bit/s]
  bool fd = false;                                     ///< CAN FD frames (RawIMU in one frame)
  std::uint32_t data_bitrate = 0;                      ///< FD data-phase bit rate [bit/s], 0: = bitrate
  std::uint8_t node_id = 20;                           ///< this controller's DroneCAN node ID (Status, NodeStatus)
  /// Period of our uavcan.protocol.NodeStatus [ns] (0: not sent; the spec wants 2..1000 ms).
  std::int64_t node_status_interval_ns = 1'000'000'000;
};

/// The whole CAN-wired gimbal with N joints, joint 1 (nearest the base) first.
template <typename S, int N> struct SystemConfig {
  BusConfig bus;
  double control_rate_hz = 1000;  ///< rate of the loop (and of the torque frames)
  std::array<JointDriveConfig<S>, std::size_t(N)> joints{};
  ImuConfig<S> imu;
  CommandInputConfig commands;
};

}  // namespace gimbal::hal::can
