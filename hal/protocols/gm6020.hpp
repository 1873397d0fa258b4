// DJI RoboMaster GM6020: grouped voltage (and current-mode) commands and feedback decoding.
// 1 Mbit/s, standard IDs, DLC 8, big-endian int16. docs/protocols.md has the layouts.
#pragma once

#include "../can_frame.hpp"
#include "bytes.hpp"
#include "reject.hpp"

#include <array>
#include <cstdint>

namespace gimbal::protocols::gm6020 {

/// Command group IDs: motors 1-4 and 5-7, voltage mode and (firmware >= 1.0.11.2, unverified)
/// current mode; feedback arrives on kFeedbackBase + motor ID (1..7).
inline constexpr std::uint16_t kVoltage1to4 = 0x1FF;
inline constexpr std::uint16_t kVoltage5to7 = 0x2FF;
inline constexpr std::uint16_t kCurrent1to4 = 0x1FE;
inline constexpr std::uint16_t kCurrent5to7 = 0x2FE;
inline constexpr std::uint16_t kFeedbackBase = 0x204;
inline constexpr int kMaxMotors = 7;
/// Command ranges: voltage about +-30000 (some firmware limits to +-25000); current +-16384 = +-3 A.
inline constexpr std::int16_t kVoltageLimit = 30000;
inline constexpr std::int16_t kCurrentLimit = 16384;
/// Rotor angle counts per turn.
inline constexpr int kAngleCounts = 8192;

enum class Mode : std::uint8_t { voltage, current };

/// One group command: the values of motors first_motor .. first_motor + 3 (1 or 5; the 4th
/// slot of the 5-7 group belongs to no GM6020 and is sent as 0).
struct GroupCommand {
  Mode mode = Mode::voltage;
  int first_motor = 1;
  std::array<std::int16_t, 4> value{};
};

/// Feedback of one motor.
template <typename S> struct Feedback {
  int motor_id = 1;              ///< 1..7
  std::uint16_t angle_raw = 0;   ///< rotor angle 0..8191 (= 0..360 deg)
  std::int16_t speed_rpm = 0;    ///< rotor speed [rpm]
  std::int16_t torque_current = 0;  ///< torque current, raw
  std::uint8_t temperature = 0;  ///< [deg C]
  S angle = S(0);                ///< rotor angle [rad], 0..2 pi
  S velocity = S(0);             ///< rotor speed [rad/s]
};

constexpr std::uint16_t group_id(Mode mode, int first_motor) {
  return mode == Mode::voltage ? (first_motor <= 4 ? kVoltage1to4 : kVoltage5to7)
                               : (first_motor <= 4 ? kCurrent1to4 : kCurrent5to7);
}
constexpr std::int16_t limit(Mode mode) { return mode == Mode::voltage ? kVoltageLimit : kCurrentLimit; }

/// The group frame; values beyond the mode's limit (or limit_override when smaller and
/// positive) are clamped. Returns true when something was clamped.
inline bool encode_group(const GroupCommand& c, hal::CanFrame& out, std::int16_t limit_override = 0) {
  std::int16_t lim = limit(c.mode);
  if (limit_override > 0 && limit_override < lim) lim = limit_override;
  out = hal::CanFrame{};
  out.id = group_id(c.mode, c.first_motor);
  out.len = 8;
  bool clamped = false;
  for (std::size_t i = 0; i < 4; ++i) {
    std::int16_t v = c.first_motor > 4 && i == 3 ? std::int16_t(0) : c.value[i];
    if (v > lim || v < -lim) {
      v = v > lim ? lim : static_cast<std::int16_t>(-lim);
      clamped = true;
    }
    store_be16(&out.data[2 * i], static_cast<std::uint16_t>(v));
  }
  return clamped;
}

/// The feedback frame a motor sends (emulated motors, round trips).
template <typename S> void encode_feedback(const Feedback<S>& fb, hal::CanFrame& out) {
  out = hal::CanFrame{};
  out.id = static_cast<std::uint32_t>(kFeedbackBase + fb.motor_id);
  out.len = 8;
  store_be16(&out.data[0], fb.angle_raw);
  store_be16(&out.data[2], static_cast<std::uint16_t>(fb.speed_rpm));
  store_be16(&out.data[4], static_cast<std::uint16_t>(fb.torque_current));
  out.data[6] = fb.temperature;
}

/// True for the IDs this codec decodes (the four command groups, feedback 0x205..0x20B).
constexpr bool is_gm6020_id(std::uint32_t id) {
  return id == kVoltage1to4 || id == kVoltage5to7 || id == kCurrent1to4 || id == kCurrent5to7 ||
         (id > kFeedbackBase && id <= kFeedbackBase + kMaxMotors);
}

/// What decode found.
template <typename S> struct Message {
  enum class Kind : std::uint8_t { command, feedback } kind = Kind::feedback;
  GroupCommand command{};
  Feedback<S> feedback{};
};

/// Decodes a command group or a feedback frame. Refuses values outside the specification:
/// an angle above 8191, a command beyond the mode's limit, a non-zero 4th slot of the 5-7 group.
template <typename S> Reject decode(const hal::CanFrame& f, Message<S>& out) {
  if (!hal::is_well_formed(f)) return Reject::malformed_frame;
  if (f.extended || f.fd) return Reject::wrong_format;
  if (!is_gm6020_id(f.id)) return Reject::unknown_id;
  if (f.rtr) return Reject::remote_frame;
  if (f.len != 8) return Reject::wrong_length;
  const std::uint8_t* d = f.data.data();
  if (f.id > kFeedbackBase && f.id <= kFeedbackBase + kMaxMotors) {
    Feedback<S> fb;
    fb.motor_id = static_cast<int>(f.id - kFeedbackBase);
    fb.angle_raw = load_be16(d);
    if (fb.angle_raw >= kAngleCounts) return Reject::out_of_range;
    fb.speed_rpm = static_cast<std::int16_t>(load_be16(d + 2));
    fb.torque_current = static_cast<std::int16_t>(load_be16(d + 4));
    fb.temperature = d[6];
    constexpr S kTwoPi = S(6.283185307179586476925286766559);
    fb.angle = S(fb.angle_raw) * (kTwoPi / S(kAngleCounts));
    fb.velocity = S(fb.speed_rpm) * (kTwoPi / S(60));
    out.kind = Message<S>::Kind::feedback;
    out.feedback = fb;
    return Reject::none;
  }
  GroupCommand c;
  c.mode = f.id == kVoltage1to4 || f.id == kVoltage5to7 ? Mode::voltage : Mode::current;
  c.first_motor = f.id == kVoltage1to4 || f.id == kCurrent1to4 ? 1 : 5;
  const std::int16_t lim = limit(c.mode);
  for (std::size_t i = 0; i < 4; ++i) {
    c.value[i] = static_cast<std::int16_t>(load_be16(d + 2 * i));
    if (c.value[i] > lim || c.value[i] < -lim) return Reject::out_of_range;
  }
  if (c.first_motor == 5 && c.value[3] != 0) return Reject::out_of_range;
  out.kind = Message<S>::Kind::command;
  out.command = c;
  return Reject::none;
}

}  // namespace gimbal::protocols::gm6020
