// Division of a 64-bit integer by one below 2^24 with 32-bit divisions only: schoolbook long
// division by 8-bit digits, each partial dividend (remainder << 8 | digit) below 2^32.
//
// Why: the Cortex-M4 divides 32 bits in hardware (UDIV); a C++ 64-bit division calls libgcc's
// __aeabi_ldivmod, whose __udivmoddi4 is 700 B of the loop image's 64 KiB flash
// (docs/performance.md). The estimator bins nanosecond times by a few milliseconds with it.
#pragma once

#include <cstdint>

namespace gimbal {

/// v /= d, returning v % d; 0 < d < 2^24.
[[gnu::noinline]] inline std::uint32_t long_divide(std::uint64_t& v, std::uint32_t d) {
  std::uint64_t q = 0;
  std::uint32_t r = 0;
  for (int s = 56; s >= 0; s -= 8) {
    const std::uint32_t x = (r << 8) | static_cast<std::uint32_t>((v >> s) & 0xFFu);
    q |= static_cast<std::uint64_t>(x / d) << s;
    r = x % d;
  }
  v = q;
  return r;
}

/// floor(a / d) for any a (also negative; INT64_MIN only with d > 1), 0 < d < 2^24. By
/// long_divide on 32-bit targets; where the CPU divides 64 bits itself (x86-64, aarch64: one
/// instruction, several times faster than eight 32-bit ones) by the compiler's division.
inline std::int64_t floor_divide(std::int64_t a, std::uint32_t d) {
#if UINTPTR_MAX > 0xFFFFFFFFu
  const std::int64_t q = a / std::int64_t(d);
  return q * std::int64_t(d) > a ? q - 1 : q;
#else
  if (a >= 0) {
    std::uint64_t v = static_cast<std::uint64_t>(a);
    long_divide(v, d);
    return static_cast<std::int64_t>(v);
  }
  // floor(a / d) = -ceil(-a / d); -a as unsigned is exact for every a, INT64_MIN too.
  std::uint64_t v = 0 - static_cast<std::uint64_t>(a);
  const std::uint32_t r = long_divide(v, d);
  return -static_cast<std::int64_t>(v) - (r != 0 ? 1 : 0);
#endif
}

}  // namespace gimbal
