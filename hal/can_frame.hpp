// One CAN or CAN FD frame as the protocol codecs see it: plain data, no OS types, fixed size.
// The bus interface that sends and receives these is not part of this header.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace gimbal::hal {

/// A classic CAN 2.0 or CAN FD data frame (or a classic remote frame).
///
/// `id` is the arbitration ID without any flag bits: 11 bits (0..0x7FF) when `extended` is
/// false, 29 bits (0..0x1FFFFFFF) when true. `len` is the number of data bytes, not the DLC
/// code: 0..8 for a classic frame, one of 0..8, 12, 16, 20, 24, 32, 48, 64 for a CAN FD frame.
/// Bytes of `data` at and after `len` are not part of the frame (encoders leave them zero).
/// A remote frame (`rtr`, classic only) carries no data; its `len` is the requested length.
struct CanFrame {
  std::uint32_t id = 0;
  bool extended = false;  ///< 29-bit identifier
  bool fd = false;        ///< CAN FD frame (up to 64 data bytes)
  bool rtr = false;       ///< classic remote transmission request
  std::uint8_t len = 0;   ///< data length in bytes
  std::array<std::uint8_t, 64> data{};
};

/// Largest arbitration ID of a standard (11-bit) and an extended (29-bit) frame.
inline constexpr std::uint32_t kMaxStandardId = 0x7FF;
inline constexpr std::uint32_t kMaxExtendedId = 0x1FFFFFFF;

/// True when n is a length a CAN FD frame can carry (0..8, 12, 16, 20, 24, 32, 48, 64).
constexpr bool is_fd_length(std::size_t n) {
  return n <= 8 || n == 12 || n == 16 || n == 20 || n == 24 || n == 32 || n == 48 || n == 64;
}

/// The smallest CAN FD frame length that holds n bytes (n <= 64; 64 for anything larger).
constexpr std::uint8_t fd_length_for(std::size_t n) {
  constexpr std::uint8_t steps[] = {12, 16, 20, 24, 32, 48, 64};
  if (n <= 8) return static_cast<std::uint8_t>(n);
  for (const std::uint8_t s : steps)
    if (n <= s) return s;
  return 64;
}

/// True when the frame's fields are consistent: ID within its width, a length the frame kind
/// allows, no remote CAN FD frame.
constexpr bool is_well_formed(const CanFrame& f) {
  if (f.id > (f.extended ? kMaxExtendedId : kMaxStandardId)) return false;
  if (f.fd) return !f.rtr && is_fd_length(f.len);
  return f.len <= 8;
}

}  // namespace gimbal::hal
