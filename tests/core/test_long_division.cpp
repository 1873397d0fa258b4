// long_divide and floor_divide (firmware/core/long_division.hpp) against the compiler's 64-bit
// division, on the edges of every 8-bit digit and on random dividends and divisors.
#include "core/long_division.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <limits>
#include <random>
#include <vector>

namespace {

using gimbal::floor_divide;
using gimbal::long_divide;

std::int64_t reference_floor(std::int64_t a, std::int64_t d) { return a >= 0 ? a / d : -((-(a + 1)) / d) - 1; }

TEST(LongDivision, EqualsTheCompilersDivision) {
  std::mt19937_64 rng(7);
  std::vector<std::uint32_t> divisors = {1, 2, 3, 7, 10, 255, 256, 257, 65535, 65536, 100'000, 2'000'000,
                                         16'000'000, (1u << 24) - 1};
  for (int i = 0; i < 40; ++i) divisors.push_back(1 + std::uint32_t(rng() % ((1u << 24) - 1)));
  std::vector<std::uint64_t> dividends = {0, 1, 255, 256, 65535, 65536, 0xFFFFFFFFull, 0x100000000ull,
                                          std::numeric_limits<std::uint64_t>::max(),
                                          std::numeric_limits<std::uint64_t>::max() - 1};
  for (int s = 0; s < 64; ++s) {
    dividends.push_back(1ull << s);
    dividends.push_back((1ull << s) - 1);
  }
  for (int i = 0; i < 2000; ++i) dividends.push_back(rng() >> (rng() % 64));
  for (const std::uint32_t d : divisors) {
    for (const std::uint64_t a : dividends) {
      std::uint64_t v = a;
      const std::uint32_t r = long_divide(v, d);
      ASSERT_EQ(v, a / d) << a << " / " << d;
      ASSERT_EQ(r, a % d) << a << " % " << d;
    }
  }
}

TEST(LongDivision, FloorDivideRoundsTowardMinusInfinity) {
  std::mt19937_64 rng(11);
  const std::uint32_t divisors[] = {1'000, 2'000'000, 2'097'152, 16'000'000, 3};
  for (const std::uint32_t d : divisors) {
    const std::int64_t dd = d;
    // Around zero and around multiples of d, both signs: the times of the estimator's bins.
    for (std::int64_t k = -5; k <= 5; ++k) {
      for (std::int64_t e = -2; e <= 2; ++e) {
        const std::int64_t a = k * dd + e;
        ASSERT_EQ(floor_divide(a, d), reference_floor(a, dd)) << a << " / " << d;
      }
    }
    for (int i = 0; i < 5000; ++i) {
      const auto a = static_cast<std::int64_t>(rng()) >> (rng() % 63);
      ASSERT_EQ(floor_divide(a, d), reference_floor(a, dd)) << a << " / " << d;
    }
    const std::int64_t lo = std::numeric_limits<std::int64_t>::min(), hi = std::numeric_limits<std::int64_t>::max();
    if (d > 1) {
      EXPECT_EQ(floor_divide(lo, d), reference_floor(lo, dd));
    }
    EXPECT_EQ(floor_divide(hi, d), reference_floor(hi, dd));
  }
  EXPECT_EQ(floor_divide(-1, 2'000'000), -1);
  EXPECT_EQ(floor_divide(-2'000'000, 2'000'000), -1);
  EXPECT_EQ(floor_divide(-2'000'001, 2'000'000), -2);
}

}  // namespace
