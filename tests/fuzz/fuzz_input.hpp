// Turning libFuzzer's bytes into CAN frames, and the check that stops a fuzz run.
#pragma once

#include "can_frame.hpp"

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace fuzz {

/// A failed invariant is a finding: print it and abort (libFuzzer saves the input).
#define FUZZ_CHECK(cond)                                                           \
  do {                                                                             \
    if (!(cond)) {                                                                 \
      std::fprintf(stderr, "%s:%d: invariant failed: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                \
    }                                                                              \
  } while (false)

/// Reads fields off the front of the input; past its end every read gives zeros.
class Input {
 public:
  Input(const std::uint8_t* data, std::size_t size) : p_(data), n_(size) {}
  bool empty() const { return n_ == 0; }
  std::size_t size() const { return n_; }
  std::uint8_t byte() {
    if (n_ == 0) return 0;
    --n_;
    return *p_++;
  }
  std::uint32_t u32() {
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= std::uint32_t(byte()) << (8 * i);
    return v;
  }
  const std::uint8_t* rest() const { return p_; }

  /// One frame: flags (bit 0 extended, 1 CAN FD, 2 RTR, 3 any length), ID (little-endian,
  /// masked to its width unless flag bit 4), length, data. Flag 3 off keeps the length legal.
  gimbal::hal::CanFrame frame() {
    gimbal::hal::CanFrame f;
    const std::uint8_t flags = byte();
    f.extended = (flags & 1u) != 0;
    f.fd = (flags & 2u) != 0;
    f.rtr = (flags & 4u) != 0;
    f.id = u32();
    if ((flags & 0x10u) == 0) f.id &= f.extended ? gimbal::hal::kMaxExtendedId : gimbal::hal::kMaxStandardId;
    std::uint8_t len = byte();
    if ((flags & 8u) == 0) len = f.fd ? gimbal::hal::fd_length_for(len % 65) : static_cast<std::uint8_t>(len % 9);
    f.len = len;
    const std::size_t n = len < 64 ? len : 64;
    for (std::size_t i = 0; i < n; ++i) f.data[i] = byte();
    return f;
  }

 private:
  const std::uint8_t* p_;
  std::size_t n_;
};

}  // namespace fuzz
