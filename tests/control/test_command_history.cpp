// CommandHistory: the ring of the last ticks' commands, and the rate they add since an instant
// (fine quadrature and closed forms for piecewise-constant accelerations).
#include "control/command_history.hpp"

#include "control_support.hpp"

namespace {

using namespace gimbal;
using namespace gimbal::control;
using gimbal::test::kMs;

template <typename S> class CommandHistoryTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(CommandHistoryTest, Scalars, gimbal::test::ScalarNames);

template <typename S> constexpr double tol() { return std::is_same_v<S, float> ? 2e-6 : 1e-13; }

TYPED_TEST(CommandHistoryTest, KeepsTheLastTicks) {
  using S = TypeParam;
  CommandHistory<S, 8> h;
  for (int k = 0; k < 12; ++k) h.push(k * kMs, Vec3<S>(S(k), S(0), S(0)));
  EXPECT_EQ(h.size(), 8);
  EXPECT_EQ(h.oldest(), 4 * kMs);
  EXPECT_EQ(h.newest(), 11 * kMs);
  // From before the record: only the ticks 4..11 count (ticks 4..10 for 1 ms each, 11 until now).
  Vec3<S> dr = h.commanded_since(0, 12 * kMs);
  EXPECT_NEAR(double(dr.x()), (4 + 5 + 6 + 7 + 8 + 9 + 10 + 11) * 1e-3, 10 * tol<S>());
  // A repeated instant replaces the newest entry (here with a zero acceleration).
  h.push(11 * kMs, Vec3<S>::Zero());
  EXPECT_EQ(h.size(), 8);
  dr = h.commanded_since(11 * kMs, 12 * kMs);
  EXPECT_EQ(dr.norm(), S(0));
}

TYPED_TEST(CommandHistoryTest, CommandedRateSinceAnInstant) {
  using S = TypeParam;
  CommandHistory<S, 16> h;
  // Ticks at 0..5 ms with accelerations a_k = (k, 0, -1) rad/s^2, each acting until the next tick;
  // the newest (5 ms) acts until now = 5.6 ms.
  for (int k = 0; k <= 5; ++k) h.push(k * kMs, Vec3<S>(S(k), S(0), S(-1)));
  const std::int64_t now = 5 * kMs + 600'000, from = 2 * kMs + 250'000;
  Vec3<S> dr = h.commanded_since(from, now);
  // The same integral by fine quadrature of the piecewise-constant acceleration: w = int_from^now a.
  double w = 0, wz = 0;
  const int n = 3'350'000;  // 1 ns steps over [from, now]
  for (int i = 0; i < n; ++i) {
    const double t = double(from + i) + 0.5;
    const int k = int(t / 1e6);
    const double a = double(k > 5 ? 5 : k);
    w += a * 1e-9;
    wz += -1e-9;
  }
  EXPECT_NEAR(double(dr.x()), w, 1e-6);
  EXPECT_NEAR(double(dr.y()), 0.0, 1e-12);
  EXPECT_NEAR(double(dr.z()), wz, 1e-6);
  // Closed form for z (constant -1 over T = 3.35 ms): -T.
  EXPECT_NEAR(double(dr.z()), -3.35e-3, 10 * tol<S>());
  // Nothing since now, and an instant before the record: only what the record holds.
  EXPECT_EQ(h.commanded_since(now, now).norm(), S(0));
  dr = h.commanded_since(-kMs, now);
  EXPECT_NEAR(double(dr.x()), (0 + 1 + 2 + 3 + 4 + 5 * 0.6) * 1e-3, 10 * tol<S>());
}

}  // namespace
