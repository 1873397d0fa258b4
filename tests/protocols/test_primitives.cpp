// The building blocks of the codecs against their specifications' own examples
// (tests/protocols/vectors/misc.txt) and against the compiler's IEEE binary16 conversion:
// DSDL bit packing, the transfer CRC, float16.
#include "vectors.hpp"

#include "protocols/dronecan/crc.hpp"
#include "protocols/dronecan/dsdl.hpp"
#include "protocols/float16.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

namespace {

using namespace gimbal::protocols;
using namespace gimbal::protocols::dronecan;

TEST(DsdlBits, SpecificationExampleIsReproducedAndReadBack) {
  const auto m = vectors::misc_matches(R"(spec bit-encoding example \(25 bits\): ([0-9A-F ]+))");
  ASSERT_EQ(m.size(), 1u);
  const auto expected = vectors::hex_bytes(m[0][1]);
  std::uint8_t buf[8] = {};
  BitWriter w(buf, sizeof buf);
  w.write(0xBEDA, 12);  // uint12: truncated to 0xEDA
  w.write_signed(-1, 3);
  w.write_signed(-5, 4);
  w.write_signed(-1, 2);
  w.write(0x88, 4);  // uint4: truncated to 8
  EXPECT_EQ(w.bit_length(), 25u);
  ASSERT_EQ(w.byte_length(), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) EXPECT_EQ(buf[i], expected[i]) << "byte " << i;

  BitReader r(buf, w.byte_length());
  std::uint64_t u = 0;
  std::int64_t s = 0;
  ASSERT_TRUE(r.read(12, u));
  EXPECT_EQ(u, 0xEDAu);
  ASSERT_TRUE(r.read_signed(3, s));
  EXPECT_EQ(s, -1);
  ASSERT_TRUE(r.read_signed(4, s));
  EXPECT_EQ(s, -5);
  ASSERT_TRUE(r.read_signed(2, s));
  EXPECT_EQ(s, -1);
  ASSERT_TRUE(r.read(4, u));
  EXPECT_EQ(u, 8u);
  EXPECT_EQ(r.remaining_bits(), 7u);
  EXPECT_FALSE(r.read(8, u));
  EXPECT_TRUE(r.truncated());
}

TEST(DsdlBits, RandomFieldSequencesRoundTrip) {
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 2000; ++trial) {
    std::uint8_t buf[64] = {};
    std::uint64_t values[16];
    unsigned widths[16];
    BitWriter w(buf, sizeof buf);
    for (int i = 0; i < 16; ++i) {
      widths[i] = 1 + static_cast<unsigned>(rng() % 32);
      values[i] = rng() & ((std::uint64_t(1) << widths[i]) - 1);
      w.write(values[i], widths[i]);
    }
    ASSERT_FALSE(w.overflow());
    BitReader r(buf, w.byte_length());
    for (int i = 0; i < 16; ++i) {
      std::uint64_t v = 0;
      ASSERT_TRUE(r.read(widths[i], v));
      EXPECT_EQ(v, values[i]);
    }
  }
}

TEST(DsdlBits, WriterRefusesToOverflow) {
  std::uint8_t buf[2] = {};
  BitWriter w(buf, sizeof buf);
  w.write(0xFFF, 12);
  w.write(0x3F, 6);
  EXPECT_TRUE(w.overflow());
  EXPECT_EQ(w.bit_length(), 12u);
}

TEST(DsdlBits, ArrayLengthPrefixWidths) {
  EXPECT_EQ(array_length_bits(36), 6u);  // RawIMU covariance
  EXPECT_EQ(array_length_bits(9), 4u);   // camera_gimbal.Status covariance
  EXPECT_EQ(array_length_bits(1), 1u);
  EXPECT_EQ(array_length_bits(255), 8u);
}

TEST(TransferCrc, CheckValueAndRawImuSeed) {
  const auto check = vectors::misc_matches(R"(CRC-16-CCITT-FALSE\('123456789'\) = 0x([0-9A-F]+))");
  ASSERT_EQ(check.size(), 1u);
  const char* text = "123456789";
  EXPECT_EQ(crc_add(kCrcInit, reinterpret_cast<const std::uint8_t*>(text), 9), std::stoul(check[0][1], nullptr, 16));
  const auto seed = vectors::misc_matches(R"(CRC seed after RawIMU signature = 0x([0-9A-F]+))");
  ASSERT_EQ(seed.size(), 1u);
  EXPECT_EQ(crc_seed(0x8280632C40E574B5ull), std::stoul(seed[0][1], nullptr, 16));
}

TEST(Float16, KnownAnswers) {
  const auto m = vectors::misc_matches(R"(float16\(([-0-9.e+]+)\) = 0x([0-9A-F]{4}) -> back (\S+))");
  ASSERT_EQ(m.size(), 8u);
  for (const auto& v : m) {
    const double x = std::stod(v[1]);
    const auto h = static_cast<std::uint16_t>(std::stoul(v[2], nullptr, 16));
    EXPECT_EQ(to_float16(static_cast<float>(x)), h) << v[0];
    EXPECT_EQ(to_float16(x), h) << v[0];
    const float back = from_float16(h);
    if (v[3] == "inf") {
      EXPECT_TRUE(std::isinf(back) && back > 0.0f) << v[0];
    } else {
      const double expected = std::stod(v[3]);  // printed with 6 significant digits
      EXPECT_NEAR(back, expected, std::abs(expected) * 5e-6) << v[0];
    }
  }
}

TEST(Float16, EveryValueRoundTripsExactly) {
  for (std::uint32_t h = 0; h <= 0xFFFF; ++h) {
    const auto x = static_cast<std::uint16_t>(h);
    const float f = from_float16(x);
    if (std::isnan(f)) {
      EXPECT_EQ(to_float16(f) & 0x7C00u, 0x7C00u);
      EXPECT_NE(to_float16(f) & 0x03FFu, 0u);
      continue;
    }
    EXPECT_EQ(to_float16(f), x) << std::hex << h;
    EXPECT_EQ(to_float16(static_cast<double>(f)), x) << std::hex << h;
  }
}

TEST(Float16, TiesGoToEvenAndSubnormalsAreKept) {
  // 1 + 2^-11 is half-way between 1 and the next float16 (1 + 2^-10): ties to even (1).
  EXPECT_EQ(to_float16(1.0f + std::ldexp(1.0f, -11)), 0x3C00u);
  // 1 + 3 * 2^-11 is half-way between 1 + 2^-10 (odd) and 1 + 2^-9: to the even one.
  EXPECT_EQ(to_float16(1.0f + 3.0f * std::ldexp(1.0f, -11)), 0x3C02u);
  EXPECT_EQ(to_float16(std::ldexp(1.0f, -24)), 0x0001u);        // smallest subnormal
  EXPECT_EQ(to_float16(std::ldexp(1.0f, -25)), 0x0000u);        // its half: tie to even zero
  EXPECT_EQ(to_float16(std::ldexp(1.5f, -25)), 0x0001u);
  EXPECT_EQ(to_float16(-0.0f), 0x8000u);
  EXPECT_EQ(to_float16(65520.0f), 0x7C00u);  // half-way to 65536 rounds to infinity
  EXPECT_EQ(to_float16(65519.0f), 0x7BFFu);
  EXPECT_EQ(to_float16(-std::numeric_limits<float>::infinity()), 0xFC00u);
}

#if defined(__aarch64__) && !defined(__clang__)
using Binary16 = __fp16;  // AArch64: IEEE binary16 (GCC 12 has no _Float16 in C++ there)
#define GIMBAL_HAVE_BINARY16 1
#elif defined(__FLT16_MAX__) && !defined(__clang__)
using Binary16 = _Float16;
#define GIMBAL_HAVE_BINARY16 1
#endif

#ifdef GIMBAL_HAVE_BINARY16
// The compiler's binary16 (IEEE, round-to-nearest-even conversions) as the oracle.
TEST(Float16, AgreesWithTheCompilersBinary16OnRandomValues) {
  std::mt19937 rng(11);
  for (int i = 0; i < 200000; ++i) {
    const auto bits = static_cast<std::uint32_t>(rng());
    float f;
    std::memcpy(&f, &bits, sizeof f);
    // Mostly values in float16's range, some far outside it.
    if (i % 4 != 0) f = std::ldexp(std::ldexp(static_cast<float>(rng() % 4096), -11) + 1.0f, static_cast<int>(rng() % 44) - 28) * ((rng() & 1) != 0 ? -1.0f : 1.0f);
    if (std::isnan(f)) continue;
    const Binary16 oracle = static_cast<Binary16>(f);
    std::uint16_t expected;
    std::memcpy(&expected, &oracle, sizeof expected);
    ASSERT_EQ(to_float16(f), expected) << f;
    const double d = static_cast<double>(f) * (1.0 + std::ldexp(1.0, -40));
    const Binary16 oracle_d = static_cast<Binary16>(d);
    std::memcpy(&expected, &oracle_d, sizeof expected);
    ASSERT_EQ(to_float16(d), expected) << d;
  }
}
#endif

}  // namespace
