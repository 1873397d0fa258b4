// gimbal::sincos against the C library: double within 1 ulp on the arguments joints see, and the
// standard library's own answer beyond the reduction's range; float (its own, no library call)
// within 2 ulp below 6433 rad, to the argument's resolution beyond, bounded beyond 2^20 rad.
#include "core/sincos.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>

namespace {

// Distance in units in the last place (F: float or double, I: the integer of its size).
template <typename F, typename I> I ulp_distance(F a, F b) {
  I ia, ib;
  std::memcpy(&ia, &a, sizeof a);
  std::memcpy(&ib, &b, sizeof b);
  if (ia < 0) ia = std::numeric_limits<I>::min() - ia;
  if (ib < 0) ib = std::numeric_limits<I>::min() - ib;
  return ia > ib ? ia - ib : ib - ia;
}
std::int64_t ulp_distance(double a, double b) { return ulp_distance<double, std::int64_t>(a, b); }
std::int32_t ulp_distance_f(float a, float b) { return ulp_distance<float, std::int32_t>(a, b); }

void expect_close(double x) {
  double s = 0, c = 0;
  gimbal::sincos<double>(x, s, c);
  EXPECT_LE(ulp_distance(s, std::sin(x)), 1) << "sin(" << x << ")";
  EXPECT_LE(ulp_distance(c, std::cos(x)), 1) << "cos(" << x << ")";
}

}  // namespace

TEST(Sincos, DoubleWithinOneUlpOfLibm) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> joint(-10.0, 10.0), wide(-8000.0, 8000.0), tiny(-1e-6, 1e-6);
  std::uniform_int_distribution<int> quadrant(-200, 200);
  for (int i = 0; i < 200000; ++i) {
    expect_close(joint(rng));
    expect_close(wide(rng));
    expect_close(tiny(rng));
    // next to multiples of pi/2, where the reduction cancels
    expect_close(quadrant(rng) * 1.5707963267948966 + tiny(rng) * 1e-3);
    if (HasFailure()) return;
  }
  for (double x : {0.0, -0.0, 1e-300, 0.7853981633974483, 1.5707963267948966, 3.141592653589793, -3.141592653589793,
                   823549.0, -823549.0})
    expect_close(x);
}

TEST(Sincos, OutsideTheReductionRangeFallsBackToLibm) {
  for (double x : {1e6, -3.5e7, 1e300}) {
    double s = 0, c = 0;
    gimbal::sincos<double>(x, s, c);
    EXPECT_EQ(s, std::sin(x));
    EXPECT_EQ(c, std::cos(x));
  }
  double s = 0, c = 0;
  gimbal::sincos<double>(std::numeric_limits<double>::quiet_NaN(), s, c);
  EXPECT_TRUE(std::isnan(s) && std::isnan(c));
  gimbal::sincos<double>(std::numeric_limits<double>::infinity(), s, c);
  EXPECT_TRUE(std::isnan(s) && std::isnan(c));
}

namespace {

// Against the double library's value of the same float argument, rounded: within 2 ulp, or
// 1e-12 absolute (next to a multiple of pi/2, where the result is tiny, the three-part
// reduction's rounding is 2e-13 absolute).
void expect_close_f(float x) {
  float s = 0, c = 0;
  gimbal::sincos<float>(x, s, c);
  const double ws = std::sin(double(x)), wc = std::cos(double(x));
  EXPECT_TRUE(ulp_distance_f(s, float(ws)) <= 2 || std::abs(double(s) - ws) < 1e-12) << "sin(" << x << ") = " << s;
  EXPECT_TRUE(ulp_distance_f(c, float(wc)) <= 2 || std::abs(double(c) - wc) < 1e-12) << "cos(" << x << ") = " << c;
  EXPECT_EQ(gimbal::sin<float>(x), s);
  EXPECT_EQ(gimbal::cos<float>(x), c);
}

}  // namespace

TEST(Sincos, FloatWithinTwoUlpOfTheLibraryBelow6433Rad) {
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<float> joint(-10.0f, 10.0f), wide(-6433.0f, 6433.0f), tiny(-1e-6f, 1e-6f);
  std::uniform_int_distribution<int> quadrant(-4000, 4000);
  for (int i = 0; i < 200000; ++i) {
    expect_close_f(joint(rng));
    expect_close_f(wide(rng));
    expect_close_f(tiny(rng));
    // the floats next to multiples of pi/2, where the reduction cancels
    const float m = float(quadrant(rng) * 1.5707963267948966);
    expect_close_f(m);
    expect_close_f(std::nextafter(m, 1e9f));
    expect_close_f(std::nextafter(m, -1e9f));
    if (HasFailure()) return;
  }
  for (float x : {0.0f, -0.0f, 1e-38f, 0.785f, -0.785f, 0.78539819f, 1.5707964f, 3.1415927f, -3.1415927f, 6433.0f, -6433.0f})
    expect_close_f(x);
}

// Beyond 6433 rad to the argument's own resolution (its ulp, at least 4.9e-4 rad there); from
// 2^20 rad bounded; NaN and infinities give NaN, as the library.
TEST(Sincos, FloatBeyondTheExactReductionIsBoundedByTheArgumentsResolution) {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<float> far(6433.0f, 1048576.0f);
  for (int i = 0; i < 100000; ++i) {
    const float x = (i % 2 ? 1.0f : -1.0f) * far(rng);
    float s = 0, c = 0;
    gimbal::sincos<float>(x, s, c);
    const double res = double(std::nextafter(std::abs(x), 3e38f) - std::abs(x));
    ASSERT_LT(std::abs(double(s) - std::sin(double(x))), res) << x;
    ASSERT_LT(std::abs(double(c) - std::cos(double(x))), res) << x;
  }
  for (float x : {1048576.0f, -3.0e6f, 4194304.0f, 1e20f, -3.4e38f}) {
    float s = 0, c = 0;
    gimbal::sincos<float>(x, s, c);
    EXPECT_TRUE(std::abs(s) <= 1.0f + 1e-6f && std::abs(c) <= 1.0f + 1e-6f) << x << ": " << s << ", " << c;
  }
  for (float x : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                  -std::numeric_limits<float>::infinity()}) {
    float s = 0, c = 0;
    gimbal::sincos<float>(x, s, c);
    EXPECT_TRUE(std::isnan(s) && std::isnan(c)) << x;
  }
}
