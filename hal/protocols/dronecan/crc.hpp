// DroneCAN transfer CRC: CRC-16-CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final
// XOR; check value of "123456789" = 0x29B1), seeded with the 8 bytes of the data type
// signature, least significant byte first, then run over the payload.
#pragma once

#include <cstddef>
#include <cstdint>

namespace gimbal::protocols::dronecan {

inline constexpr std::uint16_t kCrcInit = 0xFFFF;

constexpr std::uint16_t crc_add(std::uint16_t crc, std::uint8_t byte) {
  crc = static_cast<std::uint16_t>(crc ^ (std::uint16_t(byte) << 8));
  for (int i = 0; i < 8; ++i) {
    const std::uint32_t shifted = std::uint32_t(crc) << 1;
    crc = static_cast<std::uint16_t>((crc & 0x8000u) != 0 ? shifted ^ 0x1021u : shifted);
  }
  return crc;
}

constexpr std::uint16_t crc_add(std::uint16_t crc, const std::uint8_t* p, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) crc = crc_add(crc, p[i]);
  return crc;
}

/// The CRC state after the data type signature: where a transfer's CRC starts.
constexpr std::uint16_t crc_seed(std::uint64_t signature) {
  std::uint16_t crc = kCrcInit;
  for (int i = 0; i < 8; ++i) crc = crc_add(crc, static_cast<std::uint8_t>(signature >> (8 * i)));
  return crc;
}

}  // namespace gimbal::protocols::dronecan
