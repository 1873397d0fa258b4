// ODrive CANSimple (firmware 0.6 message set): arbitration ID = node_id << 5 | cmd_id,
// little-endian payloads, Get_ messages requested by RTR or sent cyclically.
// docs/protocols.md has the layouts and what differs in firmware 0.5.
#pragma once

#include "../can_frame.hpp"
#include "bytes.hpp"
#include "reject.hpp"

#include <cstdint>

namespace gimbal::protocols::odrive {

enum class Cmd : std::uint8_t {
  heartbeat = 0x01,
  get_error = 0x03,
  set_axis_state = 0x07,
  get_encoder_estimates = 0x09,
  set_controller_mode = 0x0B,
  set_input_torque = 0x0E,
  get_temperature = 0x15,
  clear_errors = 0x18,
};

inline constexpr int kMaxNode = 63;

/// AxisState values (IDLE 1, CLOSED_LOOP_CONTROL 8); 0..14 are defined.
enum class AxisState : std::uint8_t {
  undefined = 0,
  idle = 1,
  startup_sequence = 2,
  full_calibration_sequence = 3,
  motor_calibration = 4,
  encoder_index_search = 6,
  encoder_offset_calibration = 7,
  closed_loop_control = 8,
  lockin_spin = 9,
  encoder_dir_find = 10,
  homing = 11,
  encoder_hall_polarity_calibration = 12,
  encoder_hall_phase_calibration = 13,
  anticogging_calibration = 14,
};
inline constexpr std::uint32_t kMaxAxisState = 14;
/// ControlMode: voltage 0, torque 1, velocity 2, position 3.
enum class ControlMode : std::uint8_t { voltage = 0, torque = 1, velocity = 2, position = 3 };
inline constexpr std::uint32_t kMaxControlMode = 3;
/// InputMode: inactive 0, passthrough 1, ... tuning 8.
inline constexpr std::uint32_t kInputPassthrough = 1;
inline constexpr std::uint32_t kMaxInputMode = 8;

constexpr std::uint32_t arbitration_id(int node, Cmd cmd) {
  return (static_cast<std::uint32_t>(node) & 0x3Fu) << 5 | static_cast<std::uint32_t>(cmd);
}
constexpr int node_of(std::uint32_t id) { return static_cast<int>((id >> 5) & 0x3Fu); }
constexpr std::uint32_t cmd_of(std::uint32_t id) { return id & 0x1Fu; }

/// One decoded message; only the fields of `cmd` are meaningful. A remote (RTR) frame is a
/// request for a Get_ message: `request` is true and no field is set.
template <typename S> struct Message {
  int node = 0;
  Cmd cmd = Cmd::heartbeat;
  bool request = false;
  // Heartbeat
  std::uint32_t axis_error = 0;
  std::uint8_t axis_state = 0;
  std::uint8_t procedure_result = 0;
  bool trajectory_done = false;
  // Get_Error
  std::uint32_t active_errors = 0;
  std::uint32_t disarm_reason = 0;
  // Set_Axis_State
  std::uint32_t axis_requested_state = 0;
  // Get_Encoder_Estimates [turns], [turns/s]
  S pos_estimate = S(0);
  S vel_estimate = S(0);
  // Set_Controller_Mode
  std::uint32_t control_mode = 0;
  std::uint32_t input_mode = 0;
  // Set_Input_Torque [N m]
  S input_torque = S(0);
  // Get_Temperature [deg C]
  S fet_temperature = S(0);
  S motor_temperature = S(0);
  // Clear_Errors (optional byte)
  std::uint8_t identify = 0;
};

/// Bytes a message needs (frames may be longer, up to 8, padded with zeros).
constexpr int payload_size(Cmd c) {
  switch (c) {
    case Cmd::heartbeat: return 7;
    case Cmd::get_error: return 8;
    case Cmd::set_axis_state: return 4;
    case Cmd::get_encoder_estimates: return 8;
    case Cmd::set_controller_mode: return 8;
    case Cmd::set_input_torque: return 4;
    case Cmd::get_temperature: return 8;
    case Cmd::clear_errors: return 0;
  }
  return -1;
}

constexpr bool known_cmd(std::uint32_t c) {
  return c == 0x01 || c == 0x03 || c == 0x07 || c == 0x09 || c == 0x0B || c == 0x0E || c == 0x15 || c == 0x18;
}

/// Frame of message m (all fields of its cmd; DLC 8 with zero padding, or a remote frame of
/// DLC 8 when m.request). Non-finite floats write nothing and return false.
template <typename S> bool encode(const Message<S>& m, hal::CanFrame& out) {
  out = hal::CanFrame{};
  out.id = arbitration_id(m.node, m.cmd);
  out.len = 8;
  if (m.request) {
    out.rtr = true;
    return true;
  }
  std::uint8_t* d = out.data.data();
  auto f32 = [](S v, std::uint8_t* p) {
    if (!finite(v)) return false;
    store_le32(p, float_bits(static_cast<float>(v)));
    return true;
  };
  switch (m.cmd) {
    case Cmd::heartbeat:
      store_le32(d, m.axis_error);
      d[4] = m.axis_state;
      d[5] = m.procedure_result;
      d[6] = m.trajectory_done ? 1 : 0;
      return true;
    case Cmd::get_error:
      store_le32(d, m.active_errors);
      store_le32(d + 4, m.disarm_reason);
      return true;
    case Cmd::set_axis_state: store_le32(d, m.axis_requested_state); return true;
    case Cmd::get_encoder_estimates: return f32(m.pos_estimate, d) && f32(m.vel_estimate, d + 4);
    case Cmd::set_controller_mode:
      store_le32(d, m.control_mode);
      store_le32(d + 4, m.input_mode);
      return true;
    case Cmd::set_input_torque: return f32(m.input_torque, d);
    case Cmd::get_temperature: return f32(m.fet_temperature, d) && f32(m.motor_temperature, d + 4);
    case Cmd::clear_errors: d[0] = m.identify; return true;
  }
  return false;
}

/// Decodes a CANSimple frame. Refuses unknown commands, short frames, enumerations outside
/// their definitions (axis state, control and input mode) and non-finite floats.
template <typename S> Reject decode(const hal::CanFrame& f, Message<S>& out) {
  if (!hal::is_well_formed(f)) return Reject::malformed_frame;
  if (f.extended || f.fd) return Reject::wrong_format;
  const std::uint32_t c = cmd_of(f.id);
  if (!known_cmd(c)) return Reject::unknown_id;
  Message<S> m;
  m.node = node_of(f.id);
  m.cmd = static_cast<Cmd>(c);
  if (f.rtr) {
    m.request = true;
    out = m;
    return Reject::none;
  }
  if (f.len < payload_size(m.cmd)) return Reject::wrong_length;
  const std::uint8_t* d = f.data.data();
  auto f32 = [](const std::uint8_t* p, S& v) {
    const float x = bits_float(load_le32(p));
    v = static_cast<S>(x);
    return finite(x);
  };
  switch (m.cmd) {
    case Cmd::heartbeat:
      m.axis_error = load_le32(d);
      m.axis_state = d[4];
      m.procedure_result = d[5];
      m.trajectory_done = (d[6] & 1u) != 0;
      if (m.axis_state > kMaxAxisState) return Reject::out_of_range;
      break;
    case Cmd::get_error:
      m.active_errors = load_le32(d);
      m.disarm_reason = load_le32(d + 4);
      break;
    case Cmd::set_axis_state:
      m.axis_requested_state = load_le32(d);
      if (m.axis_requested_state > kMaxAxisState) return Reject::out_of_range;
      break;
    case Cmd::get_encoder_estimates:
      if (!f32(d, m.pos_estimate) || !f32(d + 4, m.vel_estimate)) return Reject::not_finite;
      break;
    case Cmd::set_controller_mode:
      m.control_mode = load_le32(d);
      m.input_mode = load_le32(d + 4);
      if (m.control_mode > kMaxControlMode || m.input_mode > kMaxInputMode) return Reject::out_of_range;
      break;
    case Cmd::set_input_torque:
      if (!f32(d, m.input_torque)) return Reject::not_finite;
      break;
    case Cmd::get_temperature:
      if (!f32(d, m.fet_temperature) || !f32(d + 4, m.motor_temperature)) return Reject::not_finite;
      break;
    case Cmd::clear_errors: m.identify = f.len > 0 ? d[0] : 0; break;
  }
  out = m;
  return Reject::none;
}

}  // namespace gimbal::protocols::odrive
