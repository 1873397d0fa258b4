// gimbal::smooth_sign against the C library's tanh: within a few ulp of 1 (absolute) over the
// rates a friction term sees and beyond, odd, saturated, NaN kept.
#include "core/smooth_sign.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace {

template <typename S> class SmoothSign : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(SmoothSign, Scalars);

TYPED_TEST(SmoothSign, IsTanhToAFewUlpOfOne) {
  using S = TypeParam;
  const double tol = 4.0 * double(std::numeric_limits<S>::epsilon());  // absolute
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> wide(-30.0, 30.0), near0(-1e-3, 1e-3), mid(-3.0, 3.0);
  double worst = 0;
  for (int i = 0; i < 100000; ++i) {
    for (const double xd : {wide(rng), near0(rng), mid(rng)}) {
      const S x = S(xd);
      const double got = double(gimbal::smooth_sign<S>(x)), want = std::tanh(double(x));
      worst = std::max(worst, std::abs(got - want));
      ASSERT_LE(std::abs(got - want), tol) << "x = " << double(x);
      ASSERT_EQ(gimbal::smooth_sign<S>(-x), -gimbal::smooth_sign<S>(x)) << "x = " << double(x);
      ASSERT_LE(std::abs(got), 1.0);
    }
  }
  std::printf("worst absolute difference from tanh: %.3g (%.2f eps)\n", worst,
              worst / double(std::numeric_limits<S>::epsilon()));
  EXPECT_EQ(gimbal::smooth_sign<S>(S(0)), S(0));
  EXPECT_EQ(gimbal::smooth_sign<S>(S(25)), S(1));
  EXPECT_EQ(gimbal::smooth_sign<S>(-std::numeric_limits<S>::infinity()), S(-1));
  EXPECT_TRUE(std::isnan(gimbal::smooth_sign<S>(std::numeric_limits<S>::quiet_NaN())));
}

}  // namespace
