// IEEE 754 binary16 ("float16" of DSDL), converted exactly: round to nearest, ties to even,
// subnormals kept, overflow to infinity, NaN kept (as the quiet NaN 0x7E00 with its sign).
// This is what pydronecan (Python's struct 'e') does; libcanard's fast conversion agrees on
// every value that is not exactly half-way between two float16 numbers.
#pragma once

#include "bytes.hpp"

#include <cstdint>

namespace gimbal::protocols {

namespace detail {

/// Binary16 nearest to the IEEE value with the given bits (kMant fraction bits, kExp exponent bits).
template <typename U, int kMant, int kExp> constexpr std::uint16_t to_float16(U bits) {
  const auto sign = static_cast<std::uint16_t>(((bits >> (kMant + kExp)) & 1u) << 15);
  const int exp_all_ones = (1 << kExp) - 1;
  const int e = static_cast<int>((bits >> kMant) & static_cast<U>(exp_all_ones));
  const U m = bits & ((U(1) << kMant) - 1);
  if (e == exp_all_ones) return static_cast<std::uint16_t>(sign | (m != 0 ? 0x7E00u : 0x7C00u));
  if (e == 0) return sign;  // zero or a source subnormal: far below float16's 2^-25 rounding edge
  int he = e - ((1 << (kExp - 1)) - 1) + 15;  // float16 biased exponent
  if (he >= 31) return static_cast<std::uint16_t>(sign | 0x7C00u);
  int shift = kMant - 10;
  if (he <= 0) {  // float16 subnormal: fewer mantissa bits survive
    shift += 1 - he;
    if (shift > kMant + 1) return sign;  // below half the smallest subnormal
    he = 0;
  }
  const U full = m | (U(1) << kMant);
  U q = full >> shift;
  const U rem = full & ((U(1) << shift) - 1);
  const U halfway = U(1) << (shift - 1);
  if (rem > halfway || (rem == halfway && (q & 1u) != 0)) ++q;
  // Normal: q holds the implicit bit (0x400..0x800; 0x800 carries into the exponent, up to inf).
  const std::uint32_t magnitude =
      he == 0 ? static_cast<std::uint32_t>(q) : (static_cast<std::uint32_t>(he) << 10) + static_cast<std::uint32_t>(q) - 0x400u;
  return static_cast<std::uint16_t>(sign | magnitude);
}

}  // namespace detail

/// float16 nearest to x (ties to even), from float or double without double rounding.
inline std::uint16_t to_float16(float x) { return detail::to_float16<std::uint32_t, 23, 8>(float_bits(x)); }
inline std::uint16_t to_float16(double x) { return detail::to_float16<std::uint64_t, 52, 11>(double_bits(x)); }

/// The float16 value h as a float (exact).
inline float from_float16(std::uint16_t h) {
  const std::uint32_t sign = std::uint32_t(h & 0x8000u) << 16;
  const std::uint32_t e = (h >> 10) & 0x1Fu;
  std::uint32_t m = h & 0x3FFu;
  if (e == 0x1F) return bits_float(sign | 0x7F800000u | (m << 13));
  if (e != 0) return bits_float(sign | ((e + 112u) << 23) | (m << 13));
  if (m == 0) return bits_float(sign);
  // Subnormal: normalise.
  std::uint32_t exp = 113;  // 127 - 14
  while ((m & 0x400u) == 0) {
    m <<= 1;
    --exp;
  }
  return bits_float(sign | (exp << 23) | ((m & 0x3FFu) << 13));
}

}  // namespace gimbal::protocols
