// MIT mode (Ben Katz motor controller; CubeMars/T-Motor AK, Damiao DM-J, Steadywin GIM):
// command, reply and special frames. Pure functions on CanFrame; the per-motor ranges are
// configuration (they differ by motor and firmware). docs/protocols.md has the layouts.
#pragma once

#include "../can_frame.hpp"
#include "bytes.hpp"
#include "reject.hpp"

#include <array>
#include <cstddef>
#include <cstdint>

namespace gimbal::protocols::mit {

/// Ranges of the float <-> uint mapping of one motor: position in [-p_max, p_max] [rad],
/// velocity in [-v_max, v_max] [rad/s], torque in [-t_max, t_max] [N m], kp in [0, kp_max]
/// [N m/rad], kd in [0, kd_max] [N m s/rad].
template <typename S> struct Limits {
  S p_max = S(12.5);
  S v_max = S(30);
  S t_max = S(10);
  S kp_max = S(500);
  S kd_max = S(5);
};

/// Ranges of the motors listed in docs/protocols.md (rad, rad/s, N m).
template <typename S> constexpr Limits<S> dm4310_24v() { return {S(12.5), S(30), S(10), S(500), S(5)}; }
template <typename S> constexpr Limits<S> dm4310_48v() { return {S(12.5), S(50), S(10), S(500), S(5)}; }
template <typename S> constexpr Limits<S> ak80_6_v2() { return {S(12.5), S(76), S(12), S(500), S(5)}; }
template <typename S> constexpr Limits<S> ak60_6() { return {S(12.5), S(50), S(15), S(500), S(5)}; }

/// Which firmware family formats the replies.
enum class Variant : std::uint8_t {
  ben_katz,  ///< 6 bytes (7 with a bus-voltage byte): id, p, v, t
  cubemars,  ///< 6 or 8 bytes; 8 adds temperature and an error code
  damiao,    ///< 8 bytes: id | error << 4, p, v, t, MOSFET and rotor temperature
};

/// A command: the driver applies t_ff + kp (p_des - p) + kd (v_des - v).
template <typename S> struct Command {
  S p_des = S(0);  ///< [rad]
  S v_des = S(0);  ///< [rad/s]
  S kp = S(0);     ///< [N m/rad]
  S kd = S(0);     ///< [N m s/rad]
  S t_ff = S(0);   ///< torque feed-forward [N m]
};

/// The special frames FF FF FF FF FF FF FF xx.
enum class Special : std::uint8_t {
  none = 0,
  clear_error = 0xFB,  ///< Damiao
  enter_motor_mode = 0xFC,
  exit_motor_mode = 0xFD,
  set_zero = 0xFE,  ///< blocks the bus for about 1 s on some drivers
};

/// A reply (motor state). Fields a variant does not send stay at their defaults.
template <typename S> struct Reply {
  std::uint8_t motor_id = 0;  ///< byte 0 (Damiao: its low nibble)
  S position = S(0);          ///< [rad]
  S velocity = S(0);          ///< [rad/s]
  S torque = S(0);            ///< [N m]
  std::uint8_t error = 0;     ///< Damiao: the high nibble of byte 0; CubeMars (8 bytes): byte 7
  bool has_temperature = false;
  std::int16_t temperature_mos = 0;    ///< [deg C] Damiao byte 6; CubeMars byte 6 (driver)
  std::int16_t temperature_rotor = 0;  ///< [deg C] Damiao byte 7
  bool has_vbus = false;
  std::uint8_t vbus_raw = 0;  ///< Ben Katz 7-byte form: byte 6 as sent (scale is firmware-specific)
};

/// Damiao error nibble (third-party source, unverified: keep the raw value too).
enum class DamiaoState : std::uint8_t {
  disabled = 0x0,
  enabled = 0x1,
  over_voltage = 0x8,
  under_voltage = 0x9,
  over_current = 0xA,
  mos_over_temperature = 0xB,
  coil_over_temperature = 0xC,
  communication_lost = 0xD,
  overload = 0xE,
};

/// Ben Katz's float_to_uint, clamped first (his truncates and does not clamp):
/// u = (int)((x - min) * ((1 << bits) - 1) / (max - min)). x must be finite.
template <typename S> constexpr std::uint32_t to_uint(S x, S min, S max, int bits) {
  if (x < min) x = min;
  if (x > max) x = max;
  const std::uint32_t top = (1u << bits) - 1u;
  const auto u = static_cast<std::uint32_t>((x - min) * S(top) / (max - min));
  return u < top ? u : top;  // (max - min) * top / (max - min) may round above top
}

/// uint_to_float: x = u * (max - min) / ((1 << bits) - 1) + min.
template <typename S> constexpr S to_float(std::uint32_t u, S min, S max, int bits) {
  return S(u) * (max - min) / S((1u << bits) - 1u) + min;
}

/// What encode_command did with the command.
enum class EncodeStatus : std::uint8_t { ok, clamped, not_finite };

/// The command frame on ID can_id (standard, DLC 8). Values outside the limits are clamped
/// (and say so); a NaN or infinite value writes nothing and returns not_finite.
template <typename S>
EncodeStatus encode_command(std::uint16_t can_id, const Command<S>& c, const Limits<S>& l, hal::CanFrame& out) {
  const S values[5] = {c.p_des, c.v_des, c.kp, c.kd, c.t_ff};
  for (const S v : values)
    if (!finite(v)) return EncodeStatus::not_finite;
  const bool clamped = c.p_des < -l.p_max || c.p_des > l.p_max || c.v_des < -l.v_max || c.v_des > l.v_max ||
                       c.kp < S(0) || c.kp > l.kp_max || c.kd < S(0) || c.kd > l.kd_max || c.t_ff < -l.t_max ||
                       c.t_ff > l.t_max;
  const std::uint32_t p = to_uint(c.p_des, -l.p_max, l.p_max, 16);
  const std::uint32_t v = to_uint(c.v_des, -l.v_max, l.v_max, 12);
  const std::uint32_t kp = to_uint(c.kp, S(0), l.kp_max, 12);
  const std::uint32_t kd = to_uint(c.kd, S(0), l.kd_max, 12);
  const std::uint32_t t = to_uint(c.t_ff, -l.t_max, l.t_max, 12);
  out = hal::CanFrame{};
  out.id = can_id & hal::kMaxStandardId;
  out.len = 8;
  out.data[0] = static_cast<std::uint8_t>(p >> 8);
  out.data[1] = static_cast<std::uint8_t>(p);
  out.data[2] = static_cast<std::uint8_t>(v >> 4);
  out.data[3] = static_cast<std::uint8_t>(((v & 0xFu) << 4) | (kp >> 8));
  out.data[4] = static_cast<std::uint8_t>(kp);
  out.data[5] = static_cast<std::uint8_t>(kd >> 4);
  out.data[6] = static_cast<std::uint8_t>(((kd & 0xFu) << 4) | (t >> 8));
  out.data[7] = static_cast<std::uint8_t>(t);
  return clamped ? EncodeStatus::clamped : EncodeStatus::ok;
}

/// The special frame s (not Special::none) on ID can_id.
inline void encode_special(std::uint16_t can_id, Special s, hal::CanFrame& out) {
  out = hal::CanFrame{};
  out.id = can_id & hal::kMaxStandardId;
  out.len = 8;
  for (std::size_t i = 0; i < 7; ++i) out.data[i] = 0xFF;
  out.data[7] = static_cast<std::uint8_t>(s);
}

/// Checks what every MIT frame must be: well formed, standard ID, classic data frame.
inline Reject check_classic_standard(const hal::CanFrame& f) {
  if (!hal::is_well_formed(f)) return Reject::malformed_frame;
  if (f.extended || f.fd) return Reject::wrong_format;
  if (f.rtr) return Reject::remote_frame;
  return Reject::none;
}

/// A command frame: either a special frame (special != none, command untouched) or a command.
template <typename S>
Reject decode_command(const hal::CanFrame& f, const Limits<S>& l, Command<S>& command, Special& special) {
  if (const Reject r = check_classic_standard(f); r != Reject::none) return r;
  if (f.len != 8) return Reject::wrong_length;
  const std::uint8_t* d = f.data.data();
  if (d[0] == 0xFF && d[1] == 0xFF && d[2] == 0xFF && d[3] == 0xFF && d[4] == 0xFF && d[5] == 0xFF && d[6] == 0xFF &&
      d[7] >= 0xFB && d[7] <= 0xFE) {
    special = static_cast<Special>(d[7]);
    return Reject::none;
  }
  special = Special::none;
  command.p_des = to_float(std::uint32_t(d[0]) << 8 | d[1], -l.p_max, l.p_max, 16);
  command.v_des = to_float(std::uint32_t(d[2]) << 4 | d[3] >> 4, -l.v_max, l.v_max, 12);
  command.kp = to_float(std::uint32_t(d[3] & 0xFu) << 8 | d[4], S(0), l.kp_max, 12);
  command.kd = to_float(std::uint32_t(d[5]) << 4 | d[6] >> 4, S(0), l.kd_max, 12);
  command.t_ff = to_float(std::uint32_t(d[6] & 0xFu) << 8 | d[7], -l.t_max, l.t_max, 12);
  return Reject::none;
}

/// True when a reply of this variant may have n data bytes.
constexpr bool reply_length_ok(Variant v, std::size_t n) {
  switch (v) {
    case Variant::ben_katz: return n == 6 || n == 7;
    case Variant::cubemars: return n == 6 || n == 8;
    case Variant::damiao: return n == 8;
  }
  return false;
}

/// The motor ID a reply names (byte 0; Damiao: its low nibble), or -1 if the frame cannot be
/// a reply of this variant.
inline int reply_motor_id(const hal::CanFrame& f, Variant v) {
  if (check_classic_standard(f) != Reject::none || !reply_length_ok(v, f.len)) return -1;
  return v == Variant::damiao ? (f.data[0] & 0x0F) : f.data[0];
}

/// Decodes a reply of variant v with the motor's limits l.
template <typename S> Reject decode_reply(const hal::CanFrame& f, Variant v, const Limits<S>& l, Reply<S>& out) {
  if (const Reject r = check_classic_standard(f); r != Reject::none) return r;
  if (!reply_length_ok(v, f.len)) return Reject::wrong_length;
  const std::uint8_t* d = f.data.data();
  Reply<S> r{};
  r.motor_id = v == Variant::damiao ? static_cast<std::uint8_t>(d[0] & 0x0F) : d[0];
  r.position = to_float(std::uint32_t(d[1]) << 8 | d[2], -l.p_max, l.p_max, 16);
  r.velocity = to_float(std::uint32_t(d[3]) << 4 | d[4] >> 4, -l.v_max, l.v_max, 12);
  r.torque = to_float(std::uint32_t(d[4] & 0xFu) << 8 | d[5], -l.t_max, l.t_max, 12);
  if (v == Variant::damiao) {
    r.error = static_cast<std::uint8_t>(d[0] >> 4);
    r.has_temperature = true;
    r.temperature_mos = d[6];
    r.temperature_rotor = d[7];
  } else if (v == Variant::cubemars && f.len == 8) {
    r.has_temperature = true;
    r.temperature_mos = d[6];
    r.error = d[7];
  } else if (v == Variant::ben_katz && f.len == 7) {
    r.has_vbus = true;
    r.vbus_raw = d[6];
  }
  out = r;
  return Reject::none;
}

/// The reply frame of r on ID master_id (what a motor of variant v sends; used by emulated
/// motors and round-trip tests). Values are clamped to the limits; non-finite ones give
/// not_finite and write nothing.
template <typename S>
EncodeStatus encode_reply(std::uint16_t master_id, Variant v, const Reply<S>& r, const Limits<S>& l, hal::CanFrame& out) {
  if (!finite(r.position) || !finite(r.velocity) || !finite(r.torque)) return EncodeStatus::not_finite;
  const bool clamped = r.position < -l.p_max || r.position > l.p_max || r.velocity < -l.v_max ||
                       r.velocity > l.v_max || r.torque < -l.t_max || r.torque > l.t_max;
  const std::uint32_t p = to_uint(r.position, -l.p_max, l.p_max, 16);
  const std::uint32_t vel = to_uint(r.velocity, -l.v_max, l.v_max, 12);
  const std::uint32_t t = to_uint(r.torque, -l.t_max, l.t_max, 12);
  out = hal::CanFrame{};
  out.id = master_id & hal::kMaxStandardId;
  out.data[0] = v == Variant::damiao ? static_cast<std::uint8_t>((r.motor_id & 0x0F) | (r.error << 4)) : r.motor_id;
  out.data[1] = static_cast<std::uint8_t>(p >> 8);
  out.data[2] = static_cast<std::uint8_t>(p);
  out.data[3] = static_cast<std::uint8_t>(vel >> 4);
  out.data[4] = static_cast<std::uint8_t>(((vel & 0xFu) << 4) | (t >> 8));
  out.data[5] = static_cast<std::uint8_t>(t);
  out.len = 6;
  if (v == Variant::damiao) {
    out.data[6] = static_cast<std::uint8_t>(r.temperature_mos);
    out.data[7] = static_cast<std::uint8_t>(r.temperature_rotor);
    out.len = 8;
  } else if (v == Variant::cubemars && r.has_temperature) {
    out.data[6] = static_cast<std::uint8_t>(r.temperature_mos);
    out.data[7] = r.error;
    out.len = 8;
  } else if (v == Variant::ben_katz && r.has_vbus) {
    out.data[6] = r.vbus_raw;
    out.len = 7;
  }
  return clamped ? EncodeStatus::clamped : EncodeStatus::ok;
}

/// One motor on the bus: commands go to can_id, replies come on master_id.
template <typename S> struct Motor {
  std::uint16_t can_id = 1;
  std::uint16_t master_id = 0;
  Variant variant = Variant::damiao;
  Limits<S> limits{};
};

/// What Bus::decode found in a frame.
template <typename S> struct Message {
  enum class Kind : std::uint8_t { command, special, reply } kind = Kind::reply;
  std::size_t motor = 0;  ///< index into the bus's motor table
  Command<S> command{};
  Special special = Special::none;
  Reply<S> reply{};
};

/// The MIT motors of one bus (N at most): decodes the commands and replies of every one of
/// them and counts what it refuses. Fixed size, no heap.
template <typename S, std::size_t N> class Bus {
 public:
  /// Adds a motor; false when the table is full or an ID would be ambiguous (a command ID
  /// equal to another motor's command or reply ID, or two motors replying alike).
  bool add(const Motor<S>& m) {
    if (count_ == N || m.can_id > hal::kMaxStandardId || m.master_id > hal::kMaxStandardId) return false;
    if (m.can_id == m.master_id) return false;
    for (std::size_t i = 0; i < count_; ++i) {
      const Motor<S>& o = motors_[i];
      if (o.can_id == m.can_id || o.can_id == m.master_id || o.master_id == m.can_id) return false;
      if (o.master_id == m.master_id && (reply_byte(o) == reply_byte(m) || o.variant != m.variant)) return false;
    }
    motors_[count_++] = m;
    return true;
  }
  std::size_t size() const { return count_; }
  const Motor<S>& motor(std::size_t i) const { return motors_[i]; }

  /// True when id is one of the bus's command or reply IDs.
  bool claims(std::uint32_t id) const {
    for (std::size_t i = 0; i < count_; ++i)
      if (motors_[i].can_id == id || motors_[i].master_id == id) return true;
    return false;
  }

  /// Decodes f (a command to, or a reply from, a configured motor) and counts the outcome.
  Reject decode(const hal::CanFrame& f, Message<S>& out) {
    if (const Reject r = check_classic_standard(f); r != Reject::none) return counters_.count(r);
    for (std::size_t i = 0; i < count_; ++i) {
      if (motors_[i].can_id != f.id) continue;
      out.motor = i;
      const Reject r = decode_command(f, motors_[i].limits, out.command, out.special);
      if (r == Reject::none) out.kind = out.special == Special::none ? Message<S>::Kind::command : Message<S>::Kind::special;
      return counters_.count(r);
    }
    bool reply_id = false;
    for (std::size_t i = 0; i < count_; ++i) {
      const Motor<S>& m = motors_[i];
      if (m.master_id != f.id) continue;
      reply_id = true;
      const int id = reply_motor_id(f, m.variant);
      if (id < 0) return counters_.count(Reject::wrong_length);
      if (id != reply_byte(m)) continue;
      out.motor = i;
      out.kind = Message<S>::Kind::reply;
      return counters_.count(decode_reply(f, m.variant, m.limits, out.reply));
    }
    return counters_.count(reply_id ? Reject::unknown_node : Reject::unknown_id);
  }

  const RejectCounters& counters() const { return counters_; }

 private:
  /// The motor ID its replies carry in byte 0 (Damiao: the low nibble only).
  static int reply_byte(const Motor<S>& m) { return m.variant == Variant::damiao ? (m.can_id & 0x0F) : (m.can_id & 0xFF); }

  std::array<Motor<S>, N> motors_{};
  std::size_t count_ = 0;
  RejectCounters counters_{};
};

}  // namespace gimbal::protocols::mit
