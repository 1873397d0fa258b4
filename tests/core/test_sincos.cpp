// gimbal::sincos against the C library: within 1 ulp on the arguments joints see, and the
// standard library's own answer beyond the reduction's range.
#include "core/sincos.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>

namespace {

std::int64_t ulp_distance(double a, double b) {
  std::int64_t ia, ib;
  std::memcpy(&ia, &a, sizeof a);
  std::memcpy(&ib, &b, sizeof b);
  if (ia < 0) ia = std::numeric_limits<std::int64_t>::min() - ia;
  if (ib < 0) ib = std::numeric_limits<std::int64_t>::min() - ib;
  return ia > ib ? ia - ib : ib - ia;
}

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

TEST(Sincos, FloatIsTheLibraryFunction) {
  for (float x : {0.1f, -2.5f, 100.0f}) {
    float s = 0, c = 0;
    gimbal::sincos<float>(x, s, c);
    EXPECT_EQ(s, std::sin(x));
    EXPECT_EQ(c, std::cos(x));
  }
}
