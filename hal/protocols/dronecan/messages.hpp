// DroneCAN messages the gimbal speaks: uavcan.protocol.NodeStatus,
// uavcan.equipment.ahrs.RawIMU, uavcan.equipment.camera_gimbal.AngularCommand and .Status.
// encode_* write a payload and return its length (0: does not fit or a value cannot be
// sent); decode_* read one and return why they refused it. `tao` is the tail array
// optimisation: on for classic CAN, never used on CAN FD (DroneCAN spec 4.4).
#pragma once

#include "../bytes.hpp"
#include "../float16.hpp"
#include "../reject.hpp"
#include "dsdl.hpp"
#include "transport.hpp"

#include <array>
#include <cstddef>
#include <cstdint>

namespace gimbal::protocols::dronecan {

// ---- data types ------------------------------------------------------------------------------

inline constexpr DataType kNodeStatus{341, 0x0F0868D0C1A7C6F1ull, 7};
inline constexpr DataType kRawImu{1003, 0x8280632C40E574B5ull, 120};  // 47 + 6 bits + 36 float16
inline constexpr DataType kAngularCommand{1040, 0x4AF6E57B2B2BE29Cull, 10};
inline constexpr DataType kGimbalStatus{1044, 0xB9F127865BE0D61Eull, 29};  // 10 + 4 bits + 9 float16

/// The table a Receiver of this module's messages takes, and their full names.
inline constexpr std::array<DataType, 4> kGimbalTypes{kNodeStatus, kRawImu, kAngularCommand, kGimbalStatus};
inline constexpr const char* type_name(std::uint16_t data_type_id) {
  switch (data_type_id) {
    case 341: return "uavcan.protocol.NodeStatus";
    case 1003: return "uavcan.equipment.ahrs.RawIMU";
    case 1040: return "uavcan.equipment.camera_gimbal.AngularCommand";
    case 1044: return "uavcan.equipment.camera_gimbal.Status";
  }
  return nullptr;
}

// ---- messages --------------------------------------------------------------------------------

/// uavcan.protocol.NodeStatus (every 2..1000 ms; a node silent for 3000 ms is offline).
struct NodeStatus {
  std::uint32_t uptime_sec = 0;
  std::uint8_t health = 0;    ///< OK 0, WARNING 1, ERROR 2, CRITICAL 3
  std::uint8_t mode = 0;      ///< OPERATIONAL 0, INITIALIZATION 1, MAINTENANCE 2, SOFTWARE_UPDATE 3, OFFLINE 7
  std::uint8_t sub_mode = 0;  ///< 3 bits
  std::uint16_t vendor_specific_status_code = 0;
};
inline constexpr std::uint32_t kNodeOfflineTimeoutMs = 3000;

/// uavcan.equipment.ahrs.RawIMU. Body frame X forward, Y right, Z down.
template <typename S> struct RawImu {
  std::uint64_t timestamp_usec = 0;  ///< uavcan.Timestamp (truncated uint56) [us]
  S integration_interval = S(0);     ///< [s]; <= 0: the integrals are not available
  std::array<S, 3> rate_gyro_latest{};        ///< [rad/s] (float16 on the wire)
  std::array<S, 3> rate_gyro_integral{};      ///< [rad]
  std::array<S, 3> accelerometer_latest{};    ///< [m/s^2] (float16 on the wire)
  std::array<S, 3> accelerometer_integral{};  ///< [m/s]
  std::uint8_t covariance_len = 0;            ///< 0..36
  std::array<S, 36> covariance{};             ///< float16 on the wire
};

/// uavcan.equipment.camera_gimbal.Mode command_mode values.
enum class GimbalMode : std::uint8_t {
  angular_velocity = 0,
  orientation_fixed_frame = 1,
  orientation_body_frame = 2,
  geo_poi = 3,
};

/// uavcan.equipment.camera_gimbal.AngularCommand: an orientation (or, in ANGULAR_VELOCITY
/// mode, a rate quaternion) for gimbal gimbal_id. Not valid in GEO_POI mode.
template <typename S> struct AngularCommand {
  std::uint8_t gimbal_id = 0;
  std::uint8_t command_mode = 0;  ///< Mode mode (its only field)
  std::array<S, 4> quaternion_xyzw{};
};

/// uavcan.equipment.camera_gimbal.Status.
template <typename S> struct GimbalStatus {
  std::uint8_t gimbal_id = 0;
  std::uint8_t command_mode = 0;
  std::array<S, 4> camera_orientation_in_body_frame_xyzw{};
  std::uint8_t covariance_len = 0;  ///< 0..9
  std::array<S, 9> camera_orientation_in_body_frame_covariance{};
};

// ---- field helpers ---------------------------------------------------------------------------

namespace detail {

template <typename S> void put_f16(BitWriter& w, S v) { w.write(to_float16(v), 16); }
template <typename S> void put_f32(BitWriter& w, S v) { w.write(float_bits(static_cast<float>(v)), 32); }

/// A float16 field as S; false at the end of the payload.
template <typename S> bool get_f16(BitReader& r, S& v) {
  std::uint64_t u = 0;
  if (!r.read(16, u)) return false;
  v = static_cast<S>(from_float16(static_cast<std::uint16_t>(u)));
  return true;
}
template <typename S> bool get_f32(BitReader& r, S& v) {
  std::uint64_t u = 0;
  if (!r.read(32, u)) return false;
  v = static_cast<S>(bits_float(static_cast<std::uint32_t>(u)));
  return true;
}
template <typename S, std::size_t N> bool all_finite(const std::array<S, N>& a) {
  for (const S x : a)
    if (!finite(x)) return false;
  return true;
}

/// A float16 array of at most Max items: a length prefix unless tao, else all that remains.
template <typename S, std::size_t Max>
Reject get_f16_array(BitReader& r, bool tao, std::array<S, Max>& items, std::uint8_t& count) {
  std::uint64_t n = 0;
  if (tao) {
    n = r.remaining_bits() / 16;
  } else if (!r.read(array_length_bits(Max), n)) {
    return Reject::truncated;
  }
  if (n > Max) return tao ? Reject::too_long : Reject::out_of_range;
  for (std::size_t i = 0; i < n; ++i)
    if (!get_f16(r, items[i])) return Reject::truncated;
  count = static_cast<std::uint8_t>(n);
  return Reject::none;
}

template <typename S, std::size_t Max>
void put_f16_array(BitWriter& w, bool tao, const std::array<S, Max>& items, std::uint8_t count) {
  if (!tao) w.write(count, array_length_bits(Max));
  for (std::size_t i = 0; i < count; ++i) put_f16(w, items[i]);
}

/// gimbal_id, Mode mode and a float16[4] quaternion: the head both camera_gimbal messages share.
template <typename S> void put_gimbal_head(BitWriter& w, std::uint8_t gimbal_id, std::uint8_t mode, const std::array<S, 4>& q) {
  w.write(gimbal_id, 8);
  w.write(mode, 8);
  for (const S x : q) put_f16(w, x);
}
template <typename S> bool get_gimbal_head(BitReader& r, std::uint8_t& gimbal_id, std::uint8_t& mode, std::array<S, 4>& q) {
  std::uint64_t id = 0, m = 0;
  bool ok = r.read(8, id) && r.read(8, m);
  for (S& x : q) ok = ok && get_f16(r, x);
  gimbal_id = static_cast<std::uint8_t>(id);
  mode = static_cast<std::uint8_t>(m);
  return ok;
}

}  // namespace detail

// ---- NodeStatus ------------------------------------------------------------------------------

inline std::size_t encode_node_status(const NodeStatus& m, std::uint8_t* out, std::size_t capacity) {
  BitWriter w(out, capacity);
  w.write(m.uptime_sec, 32);
  w.write(m.health, 2);
  w.write(m.mode, 3);
  w.write(m.sub_mode, 3);
  w.write(m.vendor_specific_status_code, 16);
  return w.overflow() ? 0 : w.byte_length();
}

/// Refuses a mode of 4..6 (not defined).
inline Reject decode_node_status(const std::uint8_t* p, std::size_t len, NodeStatus& out) {
  BitReader r(p, len);
  std::uint64_t v[5] = {};
  const unsigned bits[5] = {32, 2, 3, 3, 16};
  for (int i = 0; i < 5; ++i)
    if (!r.read(bits[i], v[i])) return Reject::truncated;
  NodeStatus m;
  m.uptime_sec = static_cast<std::uint32_t>(v[0]);
  m.health = static_cast<std::uint8_t>(v[1]);
  m.mode = static_cast<std::uint8_t>(v[2]);
  m.sub_mode = static_cast<std::uint8_t>(v[3]);
  m.vendor_specific_status_code = static_cast<std::uint16_t>(v[4]);
  if (m.mode > 3 && m.mode != 7) return Reject::out_of_range;
  out = m;
  return Reject::none;
}

// ---- RawIMU ----------------------------------------------------------------------------------

template <typename S>
std::size_t encode_raw_imu(const RawImu<S>& m, bool tao, std::uint8_t* out, std::size_t capacity) {
  if (m.covariance_len > 36) return 0;
  BitWriter w(out, capacity);
  w.write(m.timestamp_usec, 56);
  detail::put_f32(w, m.integration_interval);
  for (const S x : m.rate_gyro_latest) detail::put_f16(w, x);
  for (const S x : m.rate_gyro_integral) detail::put_f32(w, x);
  for (const S x : m.accelerometer_latest) detail::put_f16(w, x);
  for (const S x : m.accelerometer_integral) detail::put_f32(w, x);
  detail::put_f16_array(w, tao, m.covariance, m.covariance_len);
  return w.overflow() ? 0 : w.byte_length();
}

/// Refuses NaN or infinite measurements (covariance entries pass as sent).
template <typename S> Reject decode_raw_imu(const std::uint8_t* p, std::size_t len, bool tao, RawImu<S>& out) {
  BitReader r(p, len);
  RawImu<S> m;
  bool ok = r.read(56, m.timestamp_usec) && detail::get_f32(r, m.integration_interval);
  for (S& x : m.rate_gyro_latest) ok = ok && detail::get_f16(r, x);
  for (S& x : m.rate_gyro_integral) ok = ok && detail::get_f32(r, x);
  for (S& x : m.accelerometer_latest) ok = ok && detail::get_f16(r, x);
  for (S& x : m.accelerometer_integral) ok = ok && detail::get_f32(r, x);
  if (!ok) return Reject::truncated;
  if (const Reject e = detail::get_f16_array(r, tao, m.covariance, m.covariance_len); e != Reject::none) return e;
  if (!finite(m.integration_interval) || !detail::all_finite(m.rate_gyro_latest) ||
      !detail::all_finite(m.rate_gyro_integral) || !detail::all_finite(m.accelerometer_latest) ||
      !detail::all_finite(m.accelerometer_integral))
    return Reject::not_finite;
  out = m;
  return Reject::none;
}

// ---- camera_gimbal ---------------------------------------------------------------------------

template <typename S> std::size_t encode_angular_command(const AngularCommand<S>& m, std::uint8_t* out, std::size_t capacity) {
  BitWriter w(out, capacity);
  detail::put_gimbal_head(w, m.gimbal_id, m.command_mode, m.quaternion_xyzw);
  return w.overflow() ? 0 : w.byte_length();
}

/// Refuses GEO_POI and undefined modes, and non-finite quaternions.
template <typename S> Reject decode_angular_command(const std::uint8_t* p, std::size_t len, AngularCommand<S>& out) {
  BitReader r(p, len);
  AngularCommand<S> m;
  if (!detail::get_gimbal_head(r, m.gimbal_id, m.command_mode, m.quaternion_xyzw)) return Reject::truncated;
  if (m.command_mode > static_cast<std::uint8_t>(GimbalMode::orientation_body_frame)) return Reject::out_of_range;
  if (!detail::all_finite(m.quaternion_xyzw)) return Reject::not_finite;
  out = m;
  return Reject::none;
}

template <typename S>
std::size_t encode_gimbal_status(const GimbalStatus<S>& m, bool tao, std::uint8_t* out, std::size_t capacity) {
  if (m.covariance_len > 9) return 0;
  BitWriter w(out, capacity);
  detail::put_gimbal_head(w, m.gimbal_id, m.command_mode, m.camera_orientation_in_body_frame_xyzw);
  detail::put_f16_array(w, tao, m.camera_orientation_in_body_frame_covariance, m.covariance_len);
  return w.overflow() ? 0 : w.byte_length();
}

/// Refuses undefined modes (above GEO_POI) and non-finite orientations.
template <typename S>
Reject decode_gimbal_status(const std::uint8_t* p, std::size_t len, bool tao, GimbalStatus<S>& out) {
  BitReader r(p, len);
  GimbalStatus<S> m;
  if (!detail::get_gimbal_head(r, m.gimbal_id, m.command_mode, m.camera_orientation_in_body_frame_xyzw))
    return Reject::truncated;
  if (const Reject e = detail::get_f16_array(r, tao, m.camera_orientation_in_body_frame_covariance, m.covariance_len);
      e != Reject::none)
    return e;
  if (m.command_mode > static_cast<std::uint8_t>(GimbalMode::geo_poi)) return Reject::out_of_range;
  if (!detail::all_finite(m.camera_orientation_in_body_frame_xyzw)) return Reject::not_finite;
  out = m;
  return Reject::none;
}

}  // namespace gimbal::protocols::dronecan
