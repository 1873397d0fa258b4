// CommandHistory: the ring of the last ticks' commands, and the rate they add since an instant
// (fine quadrature and closed forms for piecewise-constant accelerations); RatePredictor on an
// exactly integrated camera.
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

// RatePredictor: a camera whose rate follows the commands plus an acceleration they do not ask
// (unmodelled friction: a constant d, then a reversal), sampled 1.5 ms late at a 1 kHz tick with
// varying commands. The rate is integrated exactly (piecewise linear). The prediction meets the
// true rate at the tick's instant once the 10 Hz low-pass has settled; the commands alone (the
// predictor before session 20) miss it by d times the age. A sample of the tick's instant is
// its own prediction.
TYPED_TEST(CommandHistoryTest, PredictorLearnsTheAccelerationTheCommandsDoNotAsk) {
  using S = TypeParam;
  const hal::TimeNs tick = kMs, age = 1'500'000;
  std::vector<hal::TimeNs> t_k;  // tick instants
  std::vector<Vec3<double>> w_k, slope_k;  // the true rate at each tick, its slope until the next
  auto rate_at = [&](hal::TimeNs t) {  // the true rate at t (t within the ticks so far)
    std::size_t k = t_k.size() - 1;
    while (t_k[k] > t) --k;
    return Vec3<double>(w_k[k] + slope_k[k] * (double(t - t_k[k]) * 1e-9));
  };
  RatePredictor<S> p;
  p.reset();
  Vec3<double> w(0.01, -0.02, 0.005), d(3.0, -2.0, 1.5);  // d [rad/s^2]: what the commands do not ask
  double worst_settled = 0, worst_commands_only = 1e9;
  for (int k = 0; k < 1200; ++k) {
    const hal::TimeNs now = 10 * kMs + k * tick;
    if (k == 800) d = -d;  // the friction reverses
    const Vec3<double> nu(20 * std::sin(0.05 * k), 15 * std::cos(0.031 * k), 5.0);
    t_k.push_back(now);
    w_k.push_back(w);
    slope_k.push_back(nu + d);
    if (k >= 2) {
      const hal::TimeNs ts = now - age;
      p.take(ts, now);
      const Vec3<S> got = p.predict(rate_at(ts).template cast<S>(), now, true);
      const double err = (got.template cast<double>() - w).norm();
      // Settled: 0.5 s after the start and after the reversal (five of the low-pass's 16 ms).
      if ((k > 500 && k < 800) || k > 1100) {
        worst_settled = std::max(worst_settled, err);
        worst_commands_only = std::min(worst_commands_only, (got.template cast<double>() - double(age) * 1e-9 *
                                                                  p.disturbance().template cast<double>() - w).norm());
      }
    }
    p.push(now, nu.template cast<S>());
    w += (nu + d) * (double(tick) * 1e-9);
  }
  const double miss = d.norm() * double(age) * 1e-9;  // 4.2e-3 rad/s
  const double bound = std::is_same_v<S, float> ? 2e-5 : 1e-9;  // rad/s
  EXPECT_LT(worst_settled, bound);
  EXPECT_GT(worst_commands_only, 0.99 * miss);
  EXPECT_NEAR(double(p.disturbance().x()), d.x(), 1e-3);
  // A sample of this instant is used as it is.
  const hal::TimeNs now = t_k.back() + tick;
  p.take(now, now);
  const Vec3<S> w0(S(0.1), S(0.2), S(0.3));
  EXPECT_EQ(p.predict(w0, now, true), w0);
}

}  // namespace
