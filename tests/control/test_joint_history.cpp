// JointHistory: the joint states of an instant between ticks (linear interpolation, held at the
// ends of the span) and the rate and rotation the commands add since an instant (closed forms
// for piecewise-constant accelerations).
#include "control/joint_history.hpp"

#include "control_support.hpp"

namespace {

using namespace gimbal;
using namespace gimbal::control;
using gimbal::test::kMs;

template <typename S> class JointHistoryTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(JointHistoryTest, Scalars, gimbal::test::ScalarNames);

template <typename S> constexpr double tol() { return std::is_same_v<S, float> ? 2e-6 : 1e-13; }

TYPED_TEST(JointHistoryTest, InterpolatesBetweenTicksAndHoldsAtTheEnds) {
  using S = TypeParam;
  JointHistory<S, 2, 8> h;
  // q = (t, -2t) [s], qd = (1, -2) over 12 ticks: the ring keeps the last 8 (t = 4 .. 11 ms).
  for (int k = 0; k < 12; ++k) h.push(k * kMs, VecN<S, 2>(S(k * 1e-3), S(-2e-3 * k)), VecN<S, 2>(S(k), S(-k)));
  EXPECT_EQ(h.size(), 8);
  EXPECT_EQ(h.oldest(), 4 * kMs);
  EXPECT_EQ(h.newest(), 11 * kMs);
  VecN<S, 2> q, qd;
  EXPECT_TRUE(h.at(7 * kMs + kMs / 4, q, qd));
  EXPECT_NEAR(double(q(0)), 7.25e-3, tol<S>());
  EXPECT_NEAR(double(q(1)), -14.5e-3, tol<S>());
  EXPECT_NEAR(double(qd(0)), 7.25, 10 * tol<S>());
  EXPECT_NEAR(double(qd(1)), -7.25, 10 * tol<S>());
  EXPECT_TRUE(h.at(20 * kMs, q, qd));  // after the newest: the newest
  EXPECT_EQ(double(q(0)), double(S(11e-3)));
  EXPECT_FALSE(h.at(2 * kMs, q, qd));  // before the oldest: the oldest, and false
  EXPECT_EQ(double(q(0)), double(S(4e-3)));
  // A repeated instant replaces the newest entry.
  h.push(11 * kMs, VecN<S, 2>(S(1), S(1)), VecN<S, 2>(S(0), S(0)));
  EXPECT_EQ(h.size(), 8);
  EXPECT_TRUE(h.at(11 * kMs, q, qd));
  EXPECT_EQ(double(q(0)), 1.0);
}

TYPED_TEST(JointHistoryTest, CommandedRateAndRotationSinceAnInstant) {
  using S = TypeParam;
  JointHistory<S, 3, 16> h;
  const VecN<S, 3> z = VecN<S, 3>::Zero();
  // Ticks at 0..5 ms with accelerations a_k = (k, 0, -1) rad/s^2, each acting until the next tick;
  // the newest (5 ms) acts until now = 5.6 ms.
  for (int k = 0; k <= 5; ++k) {
    h.push(k * kMs, z, z);
    h.set_newest_accel(Vec3<S>(S(k), S(0), S(-1)));
  }
  const std::int64_t now = 5 * kMs + 600'000, from = 2 * kMs + 250'000;
  Vec3<S> dr, da;
  h.commanded_since(from, now, dr, da);
  // The same integrals by fine quadrature of the piecewise-constant acceleration: rate change
  // w(t) = int_from^t a, rotation = int_from^now w(t) dt.
  double w = 0, angle = 0, wz = 0, anglez = 0;
  const int n = 3'350'000;  // 1 ns steps over [from, now]
  for (int i = 0; i < n; ++i) {
    const double t = double(from + i) + 0.5;
    const int k = int(t / 1e6);
    const double a = double(k > 5 ? 5 : k);
    w += a * 1e-9;
    wz += -1e-9;
    angle += w * 1e-9;
    anglez += wz * 1e-9;
  }
  EXPECT_NEAR(double(dr.x()), w, 1e-6);
  EXPECT_NEAR(double(dr.y()), 0.0, 1e-12);
  EXPECT_NEAR(double(dr.z()), wz, 1e-6);
  EXPECT_NEAR(double(da.x()), angle, 1e-9);
  EXPECT_NEAR(double(da.z()), anglez, 1e-9);
  // Closed form for z (constant -1 over T = 3.35 ms): -T and -T^2 / 2.
  EXPECT_NEAR(double(dr.z()), -3.35e-3, 10 * tol<S>());
  EXPECT_NEAR(double(da.z()), -0.5 * 3.35e-3 * 3.35e-3, 10 * tol<S>());
  // Nothing since now, and an instant before the record: only what the record holds.
  h.commanded_since(now, now, dr, da);
  EXPECT_EQ(dr.norm(), S(0));
  h.commanded_since(-kMs, now, dr, da);
  EXPECT_NEAR(double(dr.x()), (0 + 1 + 2 + 3 + 4 + 5 * 0.6) * 1e-3, 10 * tol<S>());
}

}  // namespace
