// Attitude estimator (complementary filter on SO(3)) and base estimator (eq 100-102).
#include "control/estimator.hpp"
#include "../core/random_model.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

namespace {

using namespace gimbal;
using namespace gimbal::control;
using gimbal::test::Rng;

template <typename S> class EstimatorTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(EstimatorTest, Scalars, gimbal::test::ScalarNames);

constexpr std::int64_t kMs = 1'000'000;

/// Tolerance per scalar: (float, double).
template <typename S> constexpr double pick(double f, double d) { return std::is_same_v<S, float> ? f : d; }

template <typename S> hal::ImuSample<S> sample(const Mat3<double>& R, const Vec3<double>& w, std::int64_t t,
                                               const Vec3<double>& bias = Vec3<double>::Zero(),
                                               const Vec3<double>& accel_world = Vec3<double>::Zero()) {
  hal::ImuSample<S> s;
  s.gyro = (w + bias).cast<S>();
  s.accel = (R.transpose() * (accel_world + Vec3<double>(0, 0, 9.81))).cast<S>();
  s.timestamp_ns = t;
  s.valid = true;
  return s;
}

/// No calibration, a fast crossover (any mismatch in the aiding shows).
template <typename S> EstimatorConfig<S> fast_aiding_config() {
  EstimatorConfig<S> cfg;
  cfg.calibration_s = S(0);
  cfg.levelling_s = S(0);  // aid() from the first sample
  cfg.crossover_hz = S(0.5);
  cfg.bias_crossover_hz = S(0.1);
  return cfg;
}

template <typename S> double tilt_error(const Mat3<S>& est, const Mat3<double>& truth) {
  // Angle between the estimated and the true "up" in the tool frame.
  const Vec3<double> a = est.template cast<double>().row(2).transpose(), b = truth.row(2).transpose();
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

template <typename S> double angle_between(const Mat3<S>& a, const Mat3<double>& b) {
  return so3::log<double>(Mat3<double>(a.template cast<double>().transpose() * b)).norm();
}

/// The camera turned by a about y (the levelling tests' turns).
Mat3<double> turned(double a) { return Eigen::AngleAxisd(a, Vec3<double>::UnitY()).toRotationMatrix(); }

/// The default configuration with a 0.2 s calibration, calibrated at rest in pose R: returns
/// with the estimator ready (levelling), t at its last sample.
template <typename S> AttitudeEstimator<S> calibrated_at(const Mat3<double>& R, std::int64_t& t) {
  AttitudeEstimator<S> est;
  EstimatorConfig<S> cfg;
  cfg.calibration_s = S(0.2);
  est.configure(cfg);
  while (!est.ready()) est.update(sample<S>(R, Vec3<double>::Zero(), t += kMs));
  return est;
}

// hal::nanoseconds and hal::seconds (the estimator's dt, the aid windows) give what the plain
// 64-bit conversion gives, on both sides of the 32-bit shortcut (in float, beyond it, to 1 ulp).
TYPED_TEST(EstimatorTest, TimeDifferencesConvertAsThe64BitConversion) {
  using S = TypeParam;
  for (const hal::TimeNs d : {hal::TimeNs(0), hal::TimeNs(1), hal::TimeNs(-1), hal::TimeNs(1'000'000), hal::TimeNs(-999'999),
                              hal::TimeNs(2147483646), hal::TimeNs(2147483647), hal::TimeNs(-2147483647), hal::TimeNs(-2147483648LL),
                              hal::TimeNs(5'000'000'123LL), hal::TimeNs(-5'000'000'123LL),
                              std::numeric_limits<hal::TimeNs>::max(), std::numeric_limits<hal::TimeNs>::min()}) {
    EXPECT_EQ(hal::nanoseconds<S>(d), S(d)) << d;
    EXPECT_EQ(hal::seconds<S>(d), S(d) * S(1e-9)) << d;
  }
  // Beyond 32 bits a 32-bit core converts by the two 32-bit words (no 64-bit library conversion):
  // in double the same value, in float within one rounding more (1 ulp).
  Rng rng(41);
  int differ = 0;
  for (int k = 0; k < 20000; ++k) {
    const double mag = std::ldexp(1.0, 31 + int(rng.uniform(0, 31)));
    const hal::TimeNs d = hal::TimeNs(rng.uniform(-1, 1) * mag);
    if (d > -2147483647 && d < 2147483647) continue;
    const S got = hal::nanoseconds_by_words<S>(d), want = S(d);
    EXPECT_EQ(hal::nanoseconds<S>(d), sizeof(void*) >= 8 ? want : got) << d;
    if (std::is_same_v<S, double>) {
      EXPECT_EQ(got, want) << d;
    } else {
      EXPECT_LE(std::abs(got - want), std::abs(want) * std::numeric_limits<S>::epsilon()) << d;
    }
    differ += got != want;
  }
  if (std::is_same_v<S, double>) {
    EXPECT_EQ(differ, 0);
  }
}

TYPED_TEST(EstimatorTest, CalibratesBiasAndLevelsAtRest) {
  using S = TypeParam;
  AttitudeEstimator<S> est;
  EstimatorConfig<S> cfg;
  cfg.calibration_s = S(0.5);
  est.configure(cfg);
  const Mat3<double> R = so3::exp<double>(Vec3<double>(0.2, -0.15, 0.7));
  const Vec3<double> bias(0.01, -0.02, 0.005);
  std::int64_t t = 0;
  for (; !est.ready() && t < 2000 * kMs; t += kMs) est.update(sample<S>(R, Vec3<double>::Zero(), t, bias));
  ASSERT_TRUE(est.ready());
  EXPECT_NEAR(double(t) * 1e-9, 0.5, 0.002);
  EXPECT_LT((est.bias().template cast<double>() - bias).norm(), pick<S>(1e-6, 1e-12));
  EXPECT_LT(tilt_error<S>(est.orientation(), R), pick<S>(1e-5, 1e-12));
}

// The unpowered camera may still be settling on its joints while the vehicle is at rest: a slow
// turn (within the rest gate) that the encoders see. Given the tool's orientation on the vehicle
// (R_0t from the joints), the calibration takes that turn out of the bias and levels the camera
// where it is at the end; without it the creep would be calibrated as bias (8e-3 rad/s here).
TYPED_TEST(EstimatorTest, CalibrationTakesTheJointsSettlingOutOfTheBias) {
  using S = TypeParam;
  const Mat3<double> Rb = so3::exp<double>(Vec3<double>(0.05, -0.08, 1.2));   // the vehicle, still
  const Mat3<double> R0 = so3::exp<double>(Vec3<double>(0.3, 0.4, -0.2));    // tool on the vehicle at t = 0
  const Vec3<double> creep(0.004, -0.006, 0.003), bias(0.01, -0.02, 0.005);  // {t} [rad/s]
  for (const bool given : {true, false}) {
    AttitudeEstimator<S> est;
    EstimatorConfig<S> cfg;
    cfg.calibration_s = S(0.5);
    est.configure(cfg);
    std::int64_t t = 0;
    Mat3<double> Rt = R0;
    for (; !est.ready() && t < 2000 * kMs; t += kMs) {
      Rt = R0 * so3::exp<double>(Vec3<double>(creep * (double(t) * 1e-9)));
      est.update(sample<S>(Rb * Rt, creep, t, bias), Vec3<S>::Zero(),
                 given ? Mat3<S>(Rt.cast<S>()) : Mat3<S>::Identity());
    }
    ASSERT_TRUE(est.ready());
    const double bias_error = (est.bias().template cast<double>() - bias).norm();
    if (given) {
      EXPECT_LT(bias_error, pick<S>(5e-6, 1e-12));
      EXPECT_LT(tilt_error<S>(est.orientation(), Rb * Rt), pick<S>(5e-6, 1e-12));
    } else {
      EXPECT_NEAR(bias_error, creep.norm(), 1e-4);  // what the compensation removes
    }
  }
}

TYPED_TEST(EstimatorTest, CalibrationRestartsWhenMoved) {
  using S = TypeParam;
  AttitudeEstimator<S> est;
  EstimatorConfig<S> cfg;
  cfg.calibration_s = S(0.5);
  est.configure(cfg);
  const Mat3<double> I = Mat3<double>::Identity();
  std::int64_t t = 0;
  for (; t < 300 * kMs; t += kMs) est.update(sample<S>(I, Vec3<double>::Zero(), t));
  est.update(sample<S>(I, Vec3<double>(0.3, 0, 0), t));  // a bump
  t += kMs;
  for (; t < 700 * kMs; t += kMs) est.update(sample<S>(I, Vec3<double>::Zero(), t));
  EXPECT_FALSE(est.ready());
  EXPECT_EQ(est.calibration_restarts(), 1u);
  for (; t < 900 * kMs; t += kMs) est.update(sample<S>(I, Vec3<double>::Zero(), t));
  EXPECT_TRUE(est.ready());
}

TYPED_TEST(EstimatorTest, TracksRotationByGyro) {
  using S = TypeParam;
  AttitudeEstimator<S> est;
  EstimatorConfig<S> cfg;
  cfg.calibration_s = S(0);
  est.configure(cfg);
  // A turn about a fixed axis whose rate ramps up smoothly (smoothstep over 0.2 s) to 0.6 rad/s:
  // the true attitude is exp(axis theta(t)) with theta in closed form.
  const Vec3<double> axis = Vec3<double>(0.3, -0.2, 0.5).normalized();
  const double W = 0.6, T = 0.2;
  auto theta = [&](double t) {  // integral of W s(t/T), s = 3x^2 - 2x^3
    if (t >= T) return W * (T / 2 + (t - T));
    const double x = t / T;
    return W * T * (x * x * x - x * x * x * x / 2);
  };
  auto rate = [&](double t) {
    if (t >= T) return W;
    const double x = t / T;
    return W * (3 * x * x - 2 * x * x * x);
  };
  std::int64_t t = 0;
  est.update(sample<S>(Mat3<double>::Identity(), Vec3<double>::Zero(), t));
  ASSERT_TRUE(est.ready());
  double worst = 0;
  for (int k = 1; k <= 2000; ++k) {
    t += kMs;
    const double ts = double(t) * 1e-9;
    const Mat3<double> R = so3::exp<double>(Vec3<double>(axis * theta(ts)));
    est.update(sample<S>(R, axis * rate(ts), t));
    worst = std::max(worst, angle_between<S>(est.orientation(), R));
  }
  // Trapezoidal integration of the gyro: O(dt^2) per unit time; the accelerometer agrees.
  EXPECT_LT(worst, pick<S>(2e-4, 2e-6));
}

TYPED_TEST(EstimatorTest, AccelerometerCorrectsTiltAtTheCrossover) {
  using S = TypeParam;
  AttitudeEstimator<S> est;
  EstimatorConfig<S> cfg;
  cfg.calibration_s = S(0);
  cfg.bias_crossover_hz = S(0);
  cfg.crossover_hz = S(0.5);
  cfg.accel_filter_hz = S(200);  // the vibration filter's lag out of the way: the bare first-order loop
  cfg.accel_bias_sigma = S(0);   // the complementary filter's own correction (no bias filter)
  est.configure(cfg);
  const Mat3<double> I = Mat3<double>::Identity();
  std::int64_t t = 0;
  est.update(sample<S>(I, Vec3<double>::Zero(), t));
  // The truth tilts by 0.04 rad instantly (the gyro misses it, e.g. a bias transient).
  const Mat3<double> R = so3::exp<double>(Vec3<double>(0.04, 0, 0));
  const double e0 = tilt_error<S>(est.orientation(), R);
  const double kp = 2 * 3.14159265358979 * 0.5;
  for (int k = 1; k <= 1000; ++k) est.update(sample<S>(R, Vec3<double>::Zero(), t += kMs));
  // First-order decay with rate kP = 2 pi f_c.
  EXPECT_NEAR(tilt_error<S>(est.orientation(), R), e0 * std::exp(-kp * 1.0), 2e-4);
}

TYPED_TEST(EstimatorTest, IgnoresTheAccelerometerInTurns) {
  using S = TypeParam;
  AttitudeEstimator<S> est;
  EstimatorConfig<S> cfg;
  cfg.calibration_s = S(0);
  cfg.crossover_hz = S(1);
  est.configure(cfg);
  const Mat3<double> I = Mat3<double>::Identity();
  std::int64_t t = 0;
  est.update(sample<S>(I, Vec3<double>::Zero(), t));
  // Coordinated turn: 4 m/s^2 lateral, the specific force tilts by 22 deg, |f| = 1.08 g.
  for (int k = 1; k <= 2000; ++k)
    est.update(sample<S>(I, Vec3<double>::Zero(), t += kMs, Vec3<double>::Zero(), Vec3<double>(0, 4.0, 0)));
  EXPECT_FALSE(est.accel_used());
  // The turn starts as a step: the gate closes within a few ms, before the vibration filter has
  // swung; what leaks in is bounded (here 0.09 deg for a 22 deg step at a 1 Hz crossover).
  EXPECT_LT(tilt_error<S>(est.orientation(), I), 2.5e-3);
  // Positive control: with the gate wide open the turn drags the estimate.
  cfg.accel_gate = S(0.5);
  est.configure(cfg);
  est.update(sample<S>(I, Vec3<double>::Zero(), t += kMs));
  for (int k = 1; k <= 2000; ++k)
    est.update(sample<S>(I, Vec3<double>::Zero(), t += kMs, Vec3<double>::Zero(), Vec3<double>(0, 4.0, 0)));
  EXPECT_GT(tilt_error<S>(est.orientation(), I), 0.1);
  // With the turn's acceleration supplied (autopilot), the gate passes and the tilt holds.
  est.configure(cfg);
  est.update(sample<S>(I, Vec3<double>::Zero(), t += kMs));
  for (int k = 1; k <= 2000; ++k)
    est.update(sample<S>(I, Vec3<double>::Zero(), t += kMs, Vec3<double>::Zero(), Vec3<double>(0, 4.0, 0)),
               Vec3<S>(S(0), S(4.0), S(0)));
  EXPECT_TRUE(est.accel_used());
  EXPECT_LT(tilt_error<S>(est.orientation(), I), 1e-5);
}

// A 1 g sprint (smoothstep ramps of 0.4 s) reported by an autopilot at 50 Hz, 20 ms late, as the
// mean acceleration over its 20 ms period. Delay-matched aiding compares it with this IMU's own
// specific force over the same window: the tilt holds. Positive control: the same messages used
// as they arrive (compensating each IMU sample with the latest, stale, acceleration) tilt it.
TYPED_TEST(EstimatorTest, DelayMatchedAidingRemovesTheAutopilotsLatency) {
  using S = TypeParam;
  const double A = 9.81, ramp = 0.4, hold = 1.0, t0 = 0.5;
  auto accel = [&](double t) {  // along x [m/s^2]
    auto step = [&](double u) { u = std::clamp(u, 0.0, 1.0); return u * u * (3 - 2 * u); };
    return A * (step((t - t0) / ramp) - step((t - t0 - ramp - hold) / ramp));
  };
  auto mean_accel = [&](double a, double b) {  // exact enough: 400-point midpoint rule
    double m = 0;
    for (int i = 0; i < 400; ++i) m += accel(a + (b - a) * (i + 0.5) / 400);
    return m / 400;
  };
  const double period = 0.02, latency = 0.02;
  for (const bool delay_matched : {true, false}) {
    AttitudeEstimator<S> est;
    est.configure(fast_aiding_config<S>());
    est.set_aided(delay_matched);
    const Mat3<double> I = Mat3<double>::Identity();
    std::int64_t last_message = -1;
    double latest = 0, worst = 0;
    for (std::int64_t k = 0; k <= 3000; ++k) {
      const double t = double(k) * 1e-3;
      const std::int64_t m = std::int64_t(std::floor((t - latency) / period + 1e-9));
      const bool message = t >= latency && m > last_message;
      if (message) {
        last_message = m;
        latest = mean_accel(double(m) * period - period, double(m) * period);
      }
      est.update(sample<S>(I, Vec3<double>::Zero(), k * kMs, Vec3<double>::Zero(), Vec3<double>(accel(t), 0, 0)),
                 delay_matched ? Vec3<S>::Zero() : Vec3<S>(S(latest), S(0), S(0)));
      if (message && delay_matched && m >= 1) {
        const std::int64_t ts = m * 20 * kMs;
        EXPECT_TRUE(est.aid(ts - 20 * kMs, ts, Vec3<S>(S(latest), S(0), S(9.81)))) << "t = " << t;
      }
      worst = std::max(worst, tilt_error<S>(est.orientation(), I));
    }
    if (delay_matched)
      EXPECT_LT(worst, pick<S>(1e-5, 5e-6)) << "delay-matched";  // measured 7e-7 rad, both scalars
    else
      EXPECT_GT(worst, 1e-2) << "positive control";  // measured 0.083 rad (4.7 deg)
  }
}

// A known non-gravitational acceleration of the tool (a lever arm's: 3 m/s^2 at 1 Hz along x,
// the vehicle still), known only 6.4 ms late (a differentiator's delay) and recorded at the time
// it is of: aid() takes it out of each window and the tilt holds, also with an autopilot that
// has no latency, whose windows the late record reaches only later (the aid then waits).
// Positive controls: the same values recorded at the time they arrive, and none at all.
TYPED_TEST(EstimatorTest, LateCompensationRecordedAtItsTimeIsTakenOutOfTheWindow) {
  using S = TypeParam;
  const double kPi = 3.14159265358979323846, amp = 3.0, f = 1.0;
  auto lever = [&](double t) { return t < 0 ? 0.0 : amp * std::sin(2 * kPi * f * t); };
  const std::int64_t lag = 6'366'000;  // ns
  enum class Mode { at_its_time, as_it_arrives, none };
  for (const Mode mode : {Mode::at_its_time, Mode::as_it_arrives, Mode::none}) {
    AttitudeEstimator<S> est;
    est.configure(fast_aiding_config<S>());
    const Mat3<double> I = Mat3<double>::Identity();
    double worst = 0;
    int accepted = 0;
    bool was_accepted = false;
    for (std::int64_t k = 0; k <= 3000; ++k) {
      const std::int64_t t = k * kMs;
      est.set_aided(true);
      est.update(sample<S>(I, Vec3<double>::Zero(), t, Vec3<double>::Zero(), Vec3<double>(lever(double(t) * 1e-9), 0, 0)));
      if (k % 20 == 0 && k >= 40)  // a 50 Hz autopilot without latency: the vehicle is still
        (void)est.aid(t - 20 * kMs, t, Vec3<S>(S(0), S(0), S(9.81)));
      const double known = lever(double(t - lag) * 1e-9);  // what the late estimate says now
      if (mode == Mode::at_its_time) est.record_compensation(t - lag, Vec3<S>(S(known), S(0), S(0)));
      if (mode == Mode::as_it_arrives) est.record_compensation(t, Vec3<S>(S(known), S(0), S(0)));
      if (est.aid_accepted() && !was_accepted) ++accepted;
      was_accepted = est.aid_accepted();
      worst = std::max(worst, tilt_error<S>(est.orientation(), I));
    }
    if (mode == Mode::at_its_time) {
      EXPECT_GT(accepted, 100) << "the waiting aids were applied";
      EXPECT_LT(worst, pick<S>(1e-6, 1e-7)) << "recorded at its time";  // measured 4.7e-9 (float), 2e-10 rad
    } else {
      EXPECT_GT(worst, 1e-3) << "positive control " << int(mode);  // measured 6.1e-3 (as it arrives), 0.17 rad (none)
    }
  }
}

// aid() refuses windows it has no record of (too old, in the future) and windows with a turn.
TYPED_TEST(EstimatorTest, AidRefusesUncoveredWindowsAndTurns) {
  using S = TypeParam;
  AttitudeEstimator<S> est;
  EstimatorConfig<S> cfg;
  cfg.calibration_s = S(0);
  cfg.levelling_s = S(0);
  est.configure(cfg);
  est.set_aided(true);
  const Mat3<double> I = Mat3<double>::Identity();
  const Vec3<S> up(S(0), S(0), S(9.81));
  std::int64_t t = 0;
  for (; t <= 1000 * kMs; t += kMs) est.update(sample<S>(I, Vec3<double>::Zero(), t));
  EXPECT_TRUE(est.aid(900 * kMs, 920 * kMs, up));
  EXPECT_FALSE(est.aid(500 * kMs, 520 * kMs, up)) << "older than the record";
  EXPECT_FALSE(est.aid(1100 * kMs, 1120 * kMs, up)) << "not recorded yet";
  EXPECT_FALSE(est.aid(920 * kMs, 900 * kMs, up)) << "empty window";
  EXPECT_FALSE(est.aid(900 * kMs, 920 * kMs, Vec3<S>(S(0), S(0), S(12)))) << "magnitudes disagree";
  EXPECT_FALSE(est.aid(900 * kMs, 920 * kMs, Vec3<S>(S(0), S(0), std::numeric_limits<S>::quiet_NaN())));
  for (int k = 0; k < 30; ++k, t += kMs) est.update(sample<S>(I, Vec3<double>(0, 0, 2.0), t));  // 2 rad/s
  EXPECT_FALSE(est.aid(t - 20 * kMs, t - 2 * kMs, up)) << "turning";
  EXPECT_FALSE(est.aid_accepted());
}

// Rotor vibration on the accelerometer (2 m/s^2 at 120 Hz, lateral) is filtered before it can
// tilt the estimate; the positive control with the filter opened up is pulled far more.
TYPED_TEST(EstimatorTest, RotorVibrationDoesNotTiltTheEstimate) {
  using S = TypeParam;
  auto run = [](double filter_hz) {
    AttitudeEstimator<S> est;
    EstimatorConfig<S> cfg;
    cfg.calibration_s = S(0);
    cfg.crossover_hz = S(0.5);
    cfg.accel_gate = S(0.5);
    cfg.accel_filter_hz = S(filter_hz);
    cfg.accel_bias_sigma = S(0);  // the complementary filter's per-sample correction (the bias filter averages)
    est.configure(cfg);
    const Mat3<double> I = Mat3<double>::Identity();
    std::int64_t t = 0;
    est.update(sample<S>(I, Vec3<double>::Zero(), t));
    double worst = 0;
    for (int k = 1; k <= 4000; ++k) {
      t += kMs;
      const double a = 2.0 * std::sqrt(2.0) * std::sin(2 * 3.14159265358979 * 120.0 * double(t) * 1e-9 + 0.3);
      est.update(sample<S>(I, Vec3<double>::Zero(), t, Vec3<double>::Zero(), Vec3<double>(a, 0.5 * a, 0)));
      if (k > 1000) worst = std::max(worst, tilt_error<S>(est.orientation(), I));
    }
    return worst;
  };
  const double filtered = run(5), open = run(240);
  EXPECT_LT(filtered, 6e-5);  // 0.003 deg
  EXPECT_GT(open, 10 * filtered);
}

// An accelerometer bias tilts the estimate by its part across gravity, and that part changes when
// the camera turns after the calibration (the recenter): at the run's 0.02 Hz crossover the
// estimate then crept toward its new steady state for tens of seconds (0.1 deg over a 10 s score
// in the SIL). The levelling after the calibration settles it at rest, and the run's filter
// then starts where it will stay. Aided, the levelling uses the accelerometer too (the
// autopilot's acceleration is noisier at rest) and aid() waits for its end.
TYPED_TEST(EstimatorTest, LevellingSettlesTheAccelerometerBiasAfterTheCameraTurns) {
  using S = TypeParam;
  const Vec3<double> b(0.01, -0.02, 0.06);  // accelerometer bias in {t} [m/s^2]
  const Vec3<double> w_turn(0, 2.0, 0);     // the recenter: 60 deg about y at 2 rad/s
  const int turn_ms = 524;
  struct Outcome {
    double at_end, later, aid_during, aid_after;
  };
  auto run = [&](double levelling_s, bool aided) {
    AttitudeEstimator<S> est;
    EstimatorConfig<S> cfg;
    cfg.calibration_s = S(0.5);
    cfg.levelling_s = S(levelling_s);
    cfg.accel_bias_sigma = S(0);  // the complementary filter (BiasFilter* below: with the bias filter)
    est.configure(cfg);
    est.set_aided(aided);
    Mat3<double> R = Mat3<double>::Identity();
    std::int64_t t = 0;
    auto step = [&](const Vec3<double>& w) {
      R = R * so3::exp<double>(Vec3<double>(w * 1e-3));
      hal::ImuSample<S> smp = sample<S>(R, w, t += kMs);
      smp.accel += b.cast<S>();
      est.update(smp);
    };
    while (!est.ready()) step(Vec3<double>::Zero());
    const std::int64_t ready_ns = t;
    for (int k = 0; k < turn_ms; ++k) step(w_turn);
    // The estimate's up against the biased accelerometer's: zero at the filter's steady state.
    auto mismatch = [&]() {
      const Vec3<double> u_meas = (R.transpose() * Vec3<double>(0, 0, 9.81) + b).normalized();
      const Vec3<double> u_est = est.orientation().template cast<double>().row(2).transpose();
      return std::atan2(u_meas.cross(u_est).norm(), u_meas.dot(u_est));
    };
    Outcome o{};
    const Vec3<S> expected = (Vec3<double>(0, 0, 9.81) + R * b).cast<S>();  // the IMU's own view: no correction
    while (t < ready_ns + 1900 * kMs) step(Vec3<double>::Zero());
    o.aid_during = est.aid(t - 40 * kMs, t - 20 * kMs, expected) ? 1 : 0;
    while (t < ready_ns + 2100 * kMs) step(Vec3<double>::Zero());
    o.at_end = mismatch();
    o.aid_after = est.aid(t - 40 * kMs, t - 20 * kMs, expected) ? 1 : 0;
    while (t < ready_ns + 12100 * kMs) step(Vec3<double>::Zero());
    o.later = mismatch();
    return o;
  };
  const Outcome with = run(2.0, true), without = run(0.0, false);
  EXPECT_LT(with.at_end, 2e-4) << "levelled at rest";
  EXPECT_LT(std::abs(with.later - with.at_end), 2e-4) << "and no creep after";
  EXPECT_EQ(with.aid_during, 0) << "aid() waits for the levelling";
  EXPECT_EQ(with.aid_after, 1);
  // Without (unaided, the filter corrects every sample): the turn moved b's part across g by
  // 4.8 mrad; 2 s later the estimate is still 3.7 mrad off, and creeping.
  EXPECT_GT(without.at_end, 2.5e-3);
  EXPECT_GT(without.at_end - without.later, 1e-3);
}

/// A 0.5 s calibration, the levelling's length and the bias filter's prior (0: none).
template <typename S> EstimatorConfig<S> bias_filter_config(double levelling_s, double sigma) {
  EstimatorConfig<S> cfg;
  cfg.calibration_s = S(0.5);
  cfg.levelling_s = S(levelling_s);
  cfg.accel_bias_sigma = S(sigma);
  return cfg;
}

// The accelerometer-bias filter at rest (the start-up's levelling): the calibration levels by the
// biased accelerometer; a 90 deg turn about y (the recenter) shows the bias across y, and a 60 deg
// turn about x (the probe) the rest. The bias comes out to the filter's noise floor, and with it
// the true level (the complementary filter stays tilted by the bias's part across gravity).
TYPED_TEST(EstimatorTest, BiasFilterLearnsTheBiasFromTwoTurnsAndLevelsToTheTruth) {
  using S = TypeParam;
  const Vec3<double> b(0.03, -0.02, 0.025);  // accelerometer bias in {t} [m/s^2]
  const double half_pi = 1.5707963267948966;
  struct Outcome {
    double bias_error = 0, tilt = 0;
    bool unobserved_after_one = false, unobserved_after_two = true;
    Vec3<double> direction = Vec3<double>::Zero();
  };
  auto run = [&](double sigma) {
    AttitudeEstimator<S> est;
    est.configure(bias_filter_config<S>(10, sigma));
    Mat3<double> R = Mat3<double>::Identity();
    std::int64_t t = 0;
    auto step = [&](const Vec3<double>& w, int ms) {
      for (int k = 0; k < ms; ++k) {
        R = R * so3::exp<double>(Vec3<double>(w * 1e-3));
        hal::ImuSample<S> smp = sample<S>(R, w, t += kMs);
        smp.accel += b.cast<S>();
        est.update(smp);
      }
    };
    while (!est.ready()) step(Vec3<double>::Zero(), 1);
    Outcome o;
    step(Vec3<double>::Zero(), 1000);
    step(Vec3<double>(0, half_pi, 0), 1000);
    step(Vec3<double>::Zero(), 1500);
    Vec3<S> v;
    o.unobserved_after_one = est.bias_unobserved(v, S(0.5));
    o.direction = v.template cast<double>();
    step(Vec3<double>(half_pi * 2 / 3, 0, 0), 1000);
    step(Vec3<double>::Zero(), 1500);
    o.unobserved_after_two = est.bias_unobserved(v, S(0.5));
    EXPECT_TRUE(est.levelling());
    o.bias_error = (est.accel_bias().template cast<double>() - b).norm();
    o.tilt = tilt_error<S>(est.orientation(), R);
    return o;
  };
  const Outcome kf = run(0.05), cf = run(0);
  EXPECT_TRUE(kf.unobserved_after_one);
  EXPECT_GT(std::abs(kf.direction.y()), 0.99) << "the first turn's axis: " << kf.direction.transpose();
  EXPECT_FALSE(kf.unobserved_after_two);
  EXPECT_LT(kf.bias_error, pick<S>(2e-3, 1e-3)) << "of |b| = " << b.norm();
  EXPECT_LT(kf.tilt, pick<S>(2e-4, 1e-4));
  // Positive control: without the bias filter the estimate levels to the biased accelerometer.
  EXPECT_GT(cf.tilt, 2e-3);
}

// In flight, unaided, with the camera held in one pose, the bias and the tilt are one unknown:
// the vehicle's acceleration (here 0.3 m/s^2 at 0.25 Hz, inside the gates) must not be learned
// as bias, and tilts the estimate no more than it tilts the complementary filter's.
TYPED_TEST(EstimatorTest, BiasFilterTakesNoBiasFromTheVehiclesAccelerationInOnePose) {
  using S = TypeParam;
  auto run = [](double sigma, Vec3<double>& bias) {
    AttitudeEstimator<S> est;
    est.configure(bias_filter_config<S>(0, sigma));
    const Mat3<double> I = Mat3<double>::Identity();
    std::int64_t t = 0;
    while (!est.ready()) est.update(sample<S>(I, Vec3<double>::Zero(), t += kMs));
    double worst = 0;
    for (int k = 0; k < 30000; ++k) {
      const double a = 0.3 * std::sin(2 * 3.14159265358979 * 0.25 * k * 1e-3);
      est.update(sample<S>(I, Vec3<double>::Zero(), t += kMs, Vec3<double>::Zero(), Vec3<double>(a, -0.5 * a, 0)));
      worst = std::max(worst, tilt_error<S>(est.orientation(), I));
    }
    bias = est.accel_bias().template cast<double>();
    return worst;
  };
  Vec3<double> b_kf, b_cf;
  const double kf = run(0.05, b_kf), cf = run(0, b_cf);
  EXPECT_LT(b_kf.norm(), 1e-3) << b_kf.transpose();
  EXPECT_LT(kf, 1.2 * cf) << kf << " vs " << cf;
  EXPECT_GT(cf, 1e-3);  // the acceleration does tilt a filter at this crossover
}

// Levelling ends when the vehicle moves while the camera holds still: rotor vibration (the
// accelerometer's ripple) or an acceleration out of the magnitude gate.
TYPED_TEST(EstimatorTest, LevellingEndsWhenTheVehicleMoves) {
  using S = TypeParam;
  for (const int kind : {0, 1, 2}) {  // 0: still, 1: rotor vibration, 2: a 1 m/s^2 climb
    const Mat3<double> I = Mat3<double>::Identity();
    std::int64_t t = 0;
    AttitudeEstimator<S> est = calibrated_at<S>(I, t);
    ASSERT_TRUE(est.levelling());
    for (int k = 1; k <= 1000; ++k) {
      Vec3<double> a = Vec3<double>::Zero();
      if (kind == 1) a.x() = 2.0 * std::sin(2 * 3.14159265358979 * 120 * k * 1e-3 + 0.3);
      if (kind == 2 && k > 100) a.z() = 1.0;
      est.update(sample<S>(I, Vec3<double>::Zero(), t += kMs, Vec3<double>::Zero(), a));
    }
    EXPECT_EQ(est.levelling(), kind == 0) << "kind " << kind;
  }
}

// The autopilot's heading is taken as the turn about the vertical nearest the world-frame
// difference E = R_ref R^T: with the camera pitched 60 deg down and the reference 0.3 rad of
// heading and 2 mrad of tilt away, the estimate turns by the 0.3 rad only. (The headings of the
// tool's x axis, as before, read the tilt about that axis's horizontal direction as heading,
// times tan 60 deg: 3.5 mrad off.)
TYPED_TEST(EstimatorTest, HeadingAlignmentTakesNoTiltForHeading) {
  using S = TypeParam;
  const Mat3<double> pitched = Eigen::AngleAxisd(60 * 3.14159265358979 / 180, Vec3<double>::UnitY()).toRotationMatrix();
  std::int64_t t = 0;
  const AttitudeEstimator<S> est = calibrated_at<S>(pitched, t);
  const Mat3<double> R0 = est.orientation().template cast<double>();
  for (const double tilt_axis : {0.0, 0.7, 1.9}) {  // the tilt's horizontal axis, its angle from x
    AttitudeEstimator<S> e = est;
    const double eps = 0.3, delta = 0.002;
    const Mat3<double> ref = Eigen::AngleAxisd(eps, Vec3<double>::UnitZ()).toRotationMatrix() *
                             Eigen::AngleAxisd(delta, Vec3<double>(std::cos(tilt_axis), std::sin(tilt_axis), 0)).toRotationMatrix() * R0;
    e.align_heading(ref.cast<S>(), S(1));
    const Vec3<double> turn = so3::log<double>(Mat3<double>(e.orientation().template cast<double>() * R0.transpose()));
    EXPECT_NEAR(turn.z(), eps, pick<S>(2e-6, 1e-9)) << "tilt axis " << tilt_axis;
    EXPECT_LT(turn.head<2>().norm(), pick<S>(2e-6, 1e-9)) << "the tilt is left alone";
  }
}

// The camera's own turn rings: after the start-up probe's fast turn (3 rad/s for 0.3 s) the
// force rings at 15 Hz, 1 m/s^2 decaying in 0.25 s (a long lever arm on a yaw-pitch-roll
// gimbal). That is not the vehicle moving: the levelling goes on. The ripple test (a about its
// 20 ms mean, in {t}, above half the gate) waits 0.5 s after a turn; the old one (|a| about the
// 5 Hz low-passed magnitude, above a quarter) waited 0.25 s and ended the levelling on the
// ringing. A rotor vibration that starts later still ends it within the wait.
TYPED_TEST(EstimatorTest, LevellingOutlastsTheCamerasOwnTurnButNotTheRotors) {
  using S = TypeParam;
  for (const bool rotors : {false, true}) {
    std::int64_t t = 0;
    AttitudeEstimator<S> est = calibrated_at<S>(turned(0), t);
    ASSERT_TRUE(est.levelling());
    double angle = 0;
    int ended = -1;
    for (int k = 1; k <= 2000 && ended < 0; ++k) {
      const bool turning = k <= 300;
      const double rate = turning ? 3.0 : 0.0, s_after = (k - 300) * 1e-3;
      angle += rate * 1e-3;
      Vec3<double> f = Vec3<double>::Zero();  // world frame
      if (!turning) f.z() = std::exp(-s_after / 0.25) * std::sin(2 * 3.14159265358979 * 15 * s_after);
      if (rotors && k > 1000) f.x() += 1.0 * std::sin(2 * 3.14159265358979 * 120 * k * 1e-3);
      est.update(sample<S>(turned(angle), Vec3<double>(0, rate, 0), t += kMs, Vec3<double>::Zero(), f));
      if (!est.levelling()) ended = k;
    }
    if (rotors) {
      EXPECT_GT(ended, 1000) << "not before the rotors";
      EXPECT_LT(ended, 1100) << "the rotors end it";
    } else {
      EXPECT_EQ(ended, -1) << "ended at " << ended << " ms";
    }
  }
}

// A commanded turn's first milliseconds: the camera's acceleration on its lever arm rings in the
// accelerometer before the gyro shows the turn (its rate still below a tenth of rate_gate). The
// loop flags its reference's motion (set_commanded_turn), and the levelling takes that ring for
// the camera's own; unflagged it ends the levelling, as the computed-torque law's sharp start of
// the probe's return did on random models (docs/performance.md, session 17). The flag lifted,
// rotors still end it.
TYPED_TEST(EstimatorTest, LevellingOutlastsACommandedTurnsStart) {
  using S = TypeParam;
  const double two_pi = 2 * 3.14159265358979;
  for (const bool flagged : {false, true}) {
    std::int64_t t = 0;
    AttitudeEstimator<S> est = calibrated_at<S>(turned(0), t);
    ASSERT_TRUE(est.levelling());
    double angle = 0;
    int ended = -1;
    for (int k = 1; k <= 2000 && ended < 0; ++k) {
      const bool starting = k > 600 && k <= 620;  // after 0.6 s still: past the 0.5 s ring wait
      const double rate = starting ? 0.004 * (k - 600) : 0.0;  // at most 0.08 rad/s
      angle += rate * 1e-3;
      Vec3<double> f = Vec3<double>::Zero();  // world frame
      if (starting) f.x() = 2.0 * std::sin(two_pi * 150 * k * 1e-3);
      if (k > 1500) f.x() += 1.0 * std::sin(two_pi * 120 * k * 1e-3);  // rotors
      est.set_commanded_turn(flagged && starting);
      est.update(sample<S>(turned(angle), Vec3<double>(0, rate, 0), t += kMs, Vec3<double>::Zero(), f));
      if (!est.levelling()) ended = k;
    }
    if (flagged) {
      EXPECT_GT(ended, 1500) << "not before the rotors";
      EXPECT_LT(ended, 1600) << "the rotors end it";
    } else {
      EXPECT_GT(ended, 600);
      EXPECT_LE(ended, 620) << "the unflagged ring ends it";
    }
  }
}

TYPED_TEST(EstimatorTest, LearnsAGyroBiasThatAppearsAfterCalibration) {
  using S = TypeParam;
  AttitudeEstimator<S> est;
  EstimatorConfig<S> cfg;
  cfg.calibration_s = S(0.1);
  cfg.crossover_hz = S(0.5);
  cfg.bias_crossover_hz = S(0.2);
  est.configure(cfg);
  const Mat3<double> I = Mat3<double>::Identity();
  std::int64_t t = 0;
  while (!est.ready()) est.update(sample<S>(I, Vec3<double>::Zero(), t += kMs));
  const Vec3<double> bias(0.004, -0.003, 0);  // tilt axes only: yaw bias is unobservable here
  for (int k = 0; k < 30000; ++k) est.update(sample<S>(I, Vec3<double>::Zero(), t += kMs, bias));
  EXPECT_LT((est.bias().template cast<double>() - bias).norm(), 1e-5);
  EXPECT_LT(tilt_error<S>(est.orientation(), I), 1e-5);
}

// The re-orthonormalisation every filter step ends with: from round-off (the Newton step of
// unit_scale) and from far off (the exact normalisation) it gives the long-double Gram-Schmidt of
// the same matrix, a rotation to round-off; a zero matrix stays finite.
TYPED_TEST(EstimatorTest, OrthonormalizeIsGramSchmidtOnBothBranches) {
  using S = TypeParam;
  using L = long double;
  Rng rng(77);
  const double tol = pick<S>(4e-7, 1e-15);
  for (double off : {pick<S>(1e-7, 1e-10), pick<S>(3e-5, 3e-9), 1e-3, 0.2}) {  // the first two: the Newton step
    for (int n = 0; n < 50; ++n) {
      Mat3<double> Rd = rng.rotation();
      for (int k = 0; k < 9; ++k) Rd(k / 3, k % 3) += off * rng.uniform(-1, 1);
      Mat3<S> R = Rd.cast<S>();
      const Eigen::Matrix<L, 3, 3> A = R.template cast<L>();
      Eigen::Matrix<L, 3, 1> x = A.col(0) / A.col(0).norm();
      Eigen::Matrix<L, 3, 1> y = A.col(1) - x * x.dot(A.col(1));
      y /= y.norm();
      orthonormalize<S>(R);
      const Eigen::Matrix<L, 3, 3> G = R.template cast<L>();
      EXPECT_LT(double((G.col(0) - x).norm()), tol) << "off " << off;
      EXPECT_LT(double((G.col(1) - y).norm()), tol) << "off " << off;
      EXPECT_LT(double((G.col(2) - x.cross(y)).norm()), 2 * tol) << "off " << off;
      EXPECT_LT(double((G.transpose() * G - Eigen::Matrix<L, 3, 3>::Identity()).norm()), 4 * tol) << "off " << off;
    }
  }
  Mat3<S> Z = Mat3<S>::Zero();
  orthonormalize<S>(Z);
  EXPECT_TRUE(Z.allFinite());
}

TYPED_TEST(EstimatorTest, RejectsNonFiniteAndStaleSamples) {
  using S = TypeParam;
  AttitudeEstimator<S> est;
  EstimatorConfig<S> cfg;
  cfg.calibration_s = S(0);
  est.configure(cfg);
  const Mat3<double> I = Mat3<double>::Identity();
  est.update(sample<S>(I, Vec3<double>::Zero(), 10 * kMs));
  const Mat3<S> before = est.orientation();
  hal::ImuSample<S> bad = sample<S>(I, Vec3<double>(1, 1, 1), 11 * kMs);
  bad.gyro.x() = std::numeric_limits<S>::quiet_NaN();
  est.update(bad);
  hal::ImuSample<S> inf = sample<S>(I, Vec3<double>(1, 1, 1), 12 * kMs);
  inf.accel.z() = std::numeric_limits<S>::infinity();
  est.update(inf);
  est.update(sample<S>(I, Vec3<double>(1, 1, 1), 10 * kMs));  // repeated timestamp
  est.update(sample<S>(I, Vec3<double>(1, 1, 1), 5 * kMs));   // from the past
  EXPECT_EQ(est.orientation(), before);
  EXPECT_TRUE(est.orientation().allFinite());
}

// Eq 102 solved for the base rate: omega_0 = R_0t (omega_t - J_omega qd). The tool rate is
// made by tool_twist (the body Jacobian's adjoint form), an independent path.
TYPED_TEST(EstimatorTest, BaseRateFromToolRateAndJoints) {
  using S = TypeParam;
  Rng rng(17);
  const Model<S, 3> m = test::random_model<3>(rng).template cast<S>();
  Data<S, 3> d;
  BaseEstimator<S, 3> base;
  base.configure(EstimatorConfig<S>{}, S(1000));
  for (int trial = 0; trial < 20; ++trial) {
    const VecN<S, 3> q = rng.vec<3>(-3, 3).template cast<S>(), qd = rng.vec<3>(-2, 2).template cast<S>();
    const Vec3<S> w0 = rng.vec3(-1, 1).template cast<S>();
    forward_kinematics<S, 3>(m, d, q);
    body_jacobian<S, 3>(m, d);
    Vec6<S> V0;
    V0 << w0, Vec3<S>::Zero();
    const Vec3<S> wt = tool_twist<S, 3>(d, V0, qd).template head<3>();
    const Mat3<S> R0 = rng.rotation().template cast<S>();
    const Mat3<S> Rt = R0 * d.tool.R;
    base.reset();
    base.update(d.tool, d.body_jacobian, qd, Rt, wt, Vec3<S>(Rt.transpose() * Vec3<S>(S(0), S(0), S(9.81))), nullptr);
    EXPECT_LT((base.motion().twist.template head<3>() - w0).norm(), S(pick<S>(1e-5, 1e-13)));
    EXPECT_LT((base.motion().pose.R - R0).cwiseAbs().maxCoeff(), S(pick<S>(1e-5, 1e-13)));
  }
}

// The vehicle's linear acceleration that the rate law's dynamics take is the IMU's, aided too:
// the camera's specific force turned into the world plus g (the camera held still on a
// vehicle accelerating at a), low-passed. An autopilot's acceleration is late and a mean over its
// period; fed forward, a mean that aliased the rotors' vibration rang the rate loop (session 20:
// a 15 Hz loop under 6 m/s^2 of 50 to 75 Hz vibration, 0.45 deg against 0.17 with the IMU's).
// The autopilot's attitude and rate are still taken.
TYPED_TEST(EstimatorTest, AidedBaseAccelerationIsTheImusNotTheAutopilots) {
  using S = TypeParam;
  Rng rng(37);
  const Model<S, 3> m = test::random_model<3>(rng).template cast<S>();
  Data<S, 3> d;
  forward_kinematics<S, 3>(m, d, VecN<S, 3>(S(0.2), S(-0.4), S(0.3)));
  body_jacobian<S, 3>(m, d);
  const Mat3<S> R0 = rng.rotation().template cast<S>();
  const Mat3<S> Rt = R0 * d.tool.R;
  const Vec3<S> a(S(1.5), S(-2.0), S(0.7));  // the vehicle's true acceleration, world [m/s^2]
  const Vec3<S> f = Rt.transpose() * Vec3<S>(a + Vec3<S>(S(0), S(0), S(9.81)));
  hal::VehicleState<S> v;
  v.valid = true;
  v.has_acceleration = true;
  v.acceleration = Vec3<S>(S(-4), S(3), S(5));  // a stale or aliased mean
  v.has_rate = true;
  v.rate = Vec3<S>(S(0.01), S(-0.02), S(0.03));
  BaseEstimator<S, 3> base;
  base.configure(EstimatorConfig<S>{}, S(1000));
  for (int k = 0; k < 500; ++k)  // 0.5 s: the 30 Hz low-pass settled
    base.update(d.tool, d.body_jacobian, VecN<S, 3>::Zero(), Rt, Vec3<S>::Zero(), f, &v);
  // Less the lever arm's acceleration of the autopilot's vehicle rate (the camera sits off the
  // vehicle origin; 3.6e-4 m/s^2 here).
  const Vec3<S> want = a - base.lever_acceleration();
  EXPECT_LT(base.lever_acceleration().norm(), S(1e-3));
  EXPECT_LT((base.acceleration_world() - want).norm(), S(pick<S>(1e-4, 1e-9))) << base.acceleration_world().transpose();
  const Vec3<S> body = base.motion().twist_dot.template tail<3>();
  EXPECT_LT((body - R0.transpose() * want).norm(), S(pick<S>(1e-4, 1e-9)));
  EXPECT_LT((base.motion().twist.template head<3>() - v.rate).norm(), S(pick<S>(1e-6, 1e-15)));
}

// The lever arm's acceleration d^2/dt^2 (R_0(t) p_0t(q(t))) against central differences of that
// very expression (double), on random chains with joint offsets, a base turning about two axes
// at once and every joint moving and accelerating: the joints' motion, the base's and their
// cross terms all enter.
TYPED_TEST(EstimatorTest, LeverArmAccelerationIsTheSecondDerivativeOfTheToolOffset) {
  using S = TypeParam;
  Rng rng(23);
  const double h = 1e-4;
  double worst = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const Model<double, 3> md = test::random_model<3>(rng);
    const Model<S, 3> ms = md.template cast<S>();
    const VecN<double, 3> q0 = rng.vec<3>(-3, 3), qd0 = rng.vec<3>(-3, 3), qdd0 = rng.vec<3>(-20, 20);
    const Mat3<double> Ra = rng.rotation();
    const Vec3<double> u1 = rng.vec3(-2, 2), u2 = rng.vec3(-2, 2), a1 = rng.vec3(-10, 10);
    // R_0(t) = Ra Exp(u1 t + a1 t^2 / 2) Exp(u2 t)
    auto R0 = [&](double t) {
      return Mat3<double>(Ra * so3::exp<double>(Vec3<double>(u1 * t + 0.5 * a1 * t * t)) * so3::exp<double>(Vec3<double>(u2 * t)));
    };
    auto q = [&](double t) { return VecN<double, 3>(q0 + qd0 * t + 0.5 * qdd0 * t * t); };
    auto r = [&](double t) {
      Data<double, 3> d;
      forward_kinematics<double, 3>(md, d, q(t));
      return Vec3<double>(R0(t) * d.tool.p);
    };
    auto w_body = [&](double t) {  // vee(R_0^T R_0-dot), central differences
      const Mat3<double> W = R0(t).transpose() * (R0(t + h) - R0(t - h)) / (2 * h);
      return Vec3<double>(0.5 * (W(2, 1) - W(1, 2)), 0.5 * (W(0, 2) - W(2, 0)), 0.5 * (W(1, 0) - W(0, 1)));
    };
    const Vec3<double> want = (r(h) - 2 * r(0) + r(-h)) / (h * h);
    const Vec3<double> w0 = w_body(0), w0d = (w_body(h) - w_body(-h)) / (2 * h);
    Data<S, 3> d;
    forward_kinematics<S, 3>(ms, d, q0.template cast<S>());
    body_jacobian<S, 3>(ms, d);
    const Vec3<S> got = lever_arm_acceleration<S, 3>(R0(0).template cast<S>(), d.tool, d.body_jacobian,
                                                     qd0.template cast<S>(), qdd0.template cast<S>(),
                                                     w0.template cast<S>(), w0d.template cast<S>());
    const double err = (got.template cast<double>() - want).norm() / (1.0 + want.norm());
    worst = std::max(worst, err);
    EXPECT_LT(err, pick<S>(2e-5, 1e-5)) << "trial " << trial << ": " << got.transpose() << " vs " << want.transpose();
  }
  EXPECT_GT(worst, 0.0);
}

// A yaw joint turning against the vehicle's yaw holds the camera still: no lever-arm
// acceleration, though the camera sits off the yaw axis (the rigid arm's w x (w x r) would be
// 0.04 m/s^2 at 120 deg/s and 9 mm: a 0.23 deg tilt for an accelerometer-aided estimate).
TYPED_TEST(EstimatorTest, YawJointAgainstTheVehiclesYawLeavesNoLeverAcceleration) {
  using S = TypeParam;
  Rng rng(29);
  Model<double, 3> md = test::random_model<3>(rng);
  // Joint 1 about the base's z through its origin: link 1's COM frame at c, unrotated, its screw
  // [e_z; -e_z x r] with r = -c the base origin seen from it.
  const Vec3<double> c(0.012, -0.007, -0.03), ez(0, 0, 1);
  md.home[0] = SE3<double>{Mat3<double>::Identity(), c};
  md.screw.col(0) << ez, ez.cross(c);
  md.finalize();
  const Model<S, 3> ms = md.template cast<S>();
  const double w = 120 * 3.14159265358979323846 / 180, a = 7.0;
  const VecN<double, 3> q(0.3, -0.2, 0.5), qd(-w, 0, 0), qdd(-a, 0, 0);
  Data<S, 3> d;
  forward_kinematics<S, 3>(ms, d, q.template cast<S>());
  body_jacobian<S, 3>(ms, d);
  ASSERT_GT(Vec3<double>(d.tool.p.template cast<double>()).template head<2>().norm(), 1e-3) << "the tool on the yaw axis";
  const Vec3<S> got = lever_arm_acceleration<S, 3>(Mat3<S>::Identity(), d.tool, d.body_jacobian, qd.template cast<S>(),
                                                   qdd.template cast<S>(), Vec3<S>(S(0), S(0), S(w)),
                                                   Vec3<S>(S(0), S(0), S(a)));
  EXPECT_LT(got.template cast<double>().norm(), pick<S>(1e-5, 1e-12));
}

// The base estimator's differentiators and what lag_ns() says of them. A base accelerating ever
// faster, omega_0 = b t^2 / 2, is differentiated into b (t - lag) once settled: the state-variable
// filter's 2 zeta / omega_n plus, with base_rate_filter_hz, the first-order low-pass's 1 / omega_c
// (each exact for a ramp, within half a sample). And an encoder's counts, differenced into joint
// rates, reach the base's angular acceleration at a fraction with that low-pass: above omega_n
// the differentiator alone passes them at its full gain omega_n^2 up to the Nyquist frequency.
TYPED_TEST(EstimatorTest, BaseDifferentiatorsLagByLagNsAndTheLowPassTakesTheEncoderNoise) {
  using S = TypeParam;
  Rng rng(31);
  const Model<S, 3> m = test::random_model<3>(rng).template cast<S>();
  Data<S, 3> d;
  const VecN<S, 3> q(S(0.2), S(-0.4), S(0.3));
  forward_kinematics<S, 3>(m, d, q);
  body_jacobian<S, 3>(m, d);
  const Mat3<S> Rt = d.tool.R;  // a level, unturned base: R_0 = I
  const Vec3<S> f = Rt.transpose() * Vec3<S>(S(0), S(0), S(9.81));
  const Vec3<double> axis = Vec3<double>(0.3, -0.5, 0.8).normalized();
  const double kPi = 3.14159265358979323846;
  double noise[2] = {0, 0};
  for (const double pf : {0.0, 40.0}) {
    EstimatorConfig<S> c;
    c.base_rate_filter_hz = S(pf);
    BaseEstimator<S, 3> base;
    base.configure(c, S(1000));
    const double zeta = 0.8, wn = 2 * kPi * double(c.base_angular_accel_filter_hz);
    const double expect_lag = 2 * zeta / wn + (pf > 0 ? 1 / (2 * kPi * pf) : 0);
    EXPECT_NEAR(double(base.lag_ns()) * 1e-9, expect_lag, 1e-6) << pf;
    const double b = 3.0;  // [rad/s^3]
    const VecN<S, 3> still = VecN<S, 3>::Zero();
    double t = 0;
    for (int k = 0; k <= 300; ++k) {
      t = 1e-3 * k;
      const Vec3<double> w0 = axis * (0.5 * b * t * t);
      base.update(d.tool, d.body_jacobian, still, Rt, Vec3<S>(Rt.transpose() * w0.template cast<S>()), f, nullptr);
    }
    const double delay = t - double(base.angular_acceleration().dot(axis.template cast<S>())) / b;
    EXPECT_NEAR(delay, expect_lag, 0.6e-3) << pf;  // within half a sample (measured 0.5 ms early)
    // The noise: joint 2 turns at 0.05 rad/s, its encoder (16384 counts a turn) differenced per
    // tick; the tool's gyro sees the true turn, the base is still.
    base.reset();
    const double lsb = 2 * kPi / 16384, v = 0.05;
    double prev = 0, sq = 0;
    int n = 0;
    for (int k = 1; k <= 3000; ++k) {
      const double angle = std::floor(v * 1e-3 * k / lsb) * lsb;
      VecN<S, 3> qd = VecN<S, 3>::Zero(), qd_true = VecN<S, 3>::Zero();
      qd(1) = S((angle - prev) / 1e-3);
      qd_true(1) = S(v);
      prev = angle;
      const Vec3<S> wt = d.body_jacobian.template topRows<3>() * qd_true;
      base.update(d.tool, d.body_jacobian, qd, Rt, wt, f, nullptr);
      if (k > 500) {
        sq += double(base.angular_acceleration().squaredNorm());
        ++n;
      }
    }
    noise[pf > 0 ? 1 : 0] = std::sqrt(sq / n);
  }
  EXPECT_GT(noise[0], 1.0);  // rad/s^2: the quantisation, differentiated, is there to take
  EXPECT_LT(noise[1], 0.5 * noise[0]) << noise[0] << " " << noise[1];  // measured 8.5 and 2.0 rad/s^2
}

}  // namespace
