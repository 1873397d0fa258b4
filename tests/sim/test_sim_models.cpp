// sim/plant without integration: random numbers, base motion, sensor models, model
// perturbation and the exact tool motion, against independent references (statistics with
// stated tolerances, central finite differences, the double evaluation).
#include "../core/test_support.hpp"
#include "core/dynamics.hpp"
#include "host/urdf_model.hpp"
#include "sim/plant/base_motion.hpp"
#include "sim/plant/perturb.hpp"
#include "sim/plant/random.hpp"
#include "sim/plant/sensors.hpp"
#include "sim/plant/tool_motion.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <type_traits>
#include <vector>

namespace gimbal::sim {
namespace {

using gimbal::test::near;
constexpr double kPi = 3.14159265358979323846;

Model<double, 3> gimbal_model() {
  return host::load_urdf_file(std::string(GIMBAL_SOURCE_DIR) + "/sim/models/gimbal_yrp.urdf").model<3>();
}

struct Moments {
  double mean = 0, var = 0, m3 = 0, m4 = 0;
};
Moments moments(const std::vector<double>& x) {
  Moments m;
  for (double v : x) m.mean += v;
  m.mean /= double(x.size());
  for (double v : x) {
    const double d = v - m.mean;
    m.var += d * d;
    m.m3 += d * d * d;
    m.m4 += d * d * d * d;
  }
  m.var /= double(x.size() - 1);
  m.m3 /= double(x.size());
  m.m4 /= double(x.size());
  return m;
}

// ---- Rng ---------------------------------------------------------------------------------

TEST(Rng, SameSeedSameStreamDifferentSeedDifferent) {
  Rng a(42), b(42), c(43);
  int differ = 0;
  for (int k = 0; k < 1000; ++k) {
    const std::uint64_t x = a.next();
    ASSERT_EQ(x, b.next());
    differ += x != c.next();
  }
  EXPECT_EQ(differ, 1000);
}

// 10^6 draws: the mean of U[0,1) has std 0.289/1000, its variance 1/12 has std ~0.075/1000;
// N(0,1): mean std 1e-3, variance std 1.4e-3, skewness std 2.4e-3, kurtosis std 4.9e-3.
// Tolerances are 5 standard errors.
TEST(Rng, UniformAndNormalMoments) {
  Rng r(7);
  const int n = 1000000;
  std::vector<double> u(n), z(n);
  double lo = 1, hi = 0;
  for (int k = 0; k < n; ++k) {
    u[std::size_t(k)] = r.uniform();
    lo = std::min(lo, u[std::size_t(k)]);
    hi = std::max(hi, u[std::size_t(k)]);
  }
  for (int k = 0; k < n; ++k) z[std::size_t(k)] = r.normal();
  EXPECT_GE(lo, 0.0);
  EXPECT_LT(hi, 1.0);
  const Moments mu = moments(u), mz = moments(z);
  EXPECT_NEAR(mu.mean, 0.5, 5 * 0.289e-3);
  EXPECT_NEAR(mu.var, 1.0 / 12.0, 5 * 0.075e-3);
  EXPECT_NEAR(mz.mean, 0.0, 5e-3);
  EXPECT_NEAR(mz.var, 1.0, 5 * 1.4e-3);
  EXPECT_NEAR(mz.m3, 0.0, 5 * 2.4e-3);
  EXPECT_NEAR(mz.m4, 3.0, 5 * 4.9e-3);
  // Tail: P(|z| > 3) = 0.0026998, binomial std sqrt(p/n) = 5.2e-5.
  int tail = 0;
  for (double v : z) tail += std::abs(v) > 3;
  EXPECT_NEAR(double(tail) / n, 0.0026998, 5 * 5.2e-5);
}

// Forks do not depend on what was drawn before, differ per stream, and are uncorrelated
// (sample correlation of 10^5 pairs has std 3.2e-3; tolerance 5 std).
TEST(Rng, ForksAreReproducibleAndIndependent) {
  Rng a(99);
  const Rng f1 = a.fork(1);
  for (int k = 0; k < 10; ++k) a.next();
  Rng f1_again = a.fork(1), f1_copy = f1;
  for (int k = 0; k < 100; ++k) ASSERT_EQ(f1_copy.next(), f1_again.next());
  Rng x = a.fork(1), y = a.fork(2), parent(99);
  const int n = 100000;
  double sxy = 0, sxx = 0, syy = 0, sxp = 0;
  for (int k = 0; k < n; ++k) {
    const double u = x.normal(), v = y.normal(), p = parent.normal();
    sxy += u * v;
    sxx += u * u;
    syy += v * v;
    sxp += u * p;
  }
  EXPECT_LT(std::abs(sxy / std::sqrt(sxx * syy)), 5 * 3.2e-3);
  EXPECT_LT(std::abs(sxp / n), 5 * 3.2e-3);
  Rng s1 = a.fork(1), s2 = a.fork(2);
  EXPECT_NE(s1.next(), s2.next());
}

// ---- Base motion -------------------------------------------------------------------------

template <typename S> BaseMotionConfig<S> busy_config() {
  BaseMotionConfig<S> c;
  c.yaw = S(0.4);
  c.pitch = S(-0.2);
  c.roll = S(0.15);
  c.position = Vec3<S>(S(1), S(-2), S(0.5));
  c.vibration.angular_rms = Vec3<S>(S(0.3), S(0.2), S(0.4));
  c.vibration.linear_rms = Vec3<S>(S(2), S(1.5), S(3));
  c.gust.angle_rms = Vec3<S>(S(0.05), S(0.04), S(0.03));
  c.gust.linear_rms = Vec3<S>(S(0.5), S(0.5), S(0.3));
  // Onsets (rotors spinning up): t = 0.37 in the derivative test falls inside both ramps.
  c.vibration.start_s = S(0.2);
  c.vibration.ramp_s = S(0.4);
  c.gust.start_s = S(0.1);
  c.gust.ramp_s = S(0.6);
  Maneuver<S> m;
  m.kind = ManeuverKind::yaw_rate_step;
  m.amplitude = S(1.5);
  m.start_s = S(1);
  m.duration_s = S(2);
  m.ramp_s = S(0.3);
  c.add(m);
  m.kind = ManeuverKind::roll_swing;
  m.amplitude = S(0.3);
  m.frequency_hz = S(1.2);
  m.start_s = S(2);
  m.duration_s = S(3);
  m.ramp_s = S(0.5);
  c.add(m);
  m.kind = ManeuverKind::pitch_swing;
  m.amplitude = S(0.25);
  m.frequency_hz = S(0.7);
  m.start_s = S(0.5);
  c.add(m);
  m.kind = ManeuverKind::linear_acceleration;
  m.amplitude = S(9);
  m.direction = Vec3<S>(S(1), S(1), S(0.3));
  m.start_s = S(1.5);
  m.duration_s = S(2);
  m.ramp_s = S(0.4);
  c.add(m);
  return c;
}

Vec3<double> rate_from_poses(const Mat3<double>& Rm, const Mat3<double>& Rp, double h) {
  return so3::log<double>(Rm.transpose() * Rp) / (2 * h);  // body rate at the midpoint
}

// Body twist vs central differences of the pose (log(R(t-h)^T R(t+h)) / 2h, R^T dp/dt) and
// twist_dot vs central differences of the twist, at times inside every ramp and swing.
// h = 1e-6 s: truncation (w h)^2 / 6 ~ 3e-7 relative at 200 Hz, roundoff ~1e-10.
TEST(BaseMotion, TwistAndTwistDotAreDerivatives) {
  const BaseMotionGenerator<double> gen(busy_config<double>(), 5);
  const double h = 1e-6;
  double worst_w = 0, worst_v = 0, worst_a = 0;
  for (double t : {0.0, 0.37, 1.1, 1.2, 1.55, 2.1, 2.9, 3.3, 3.7, 4.6, 4.9, 6.0}) {
    const auto s = gen.sample(t), sm = gen.sample(t - h), sp = gen.sample(t + h);
    const Vec3<double> w_fd = rate_from_poses(sm.motion.pose.R, sp.motion.pose.R, h);
    const Vec3<double> v_fd = s.motion.pose.R.transpose() * (sp.motion.pose.p - sm.motion.pose.p) / (2 * h);
    const Vec6<double> td_fd = (sp.motion.twist - sm.motion.twist) / (2 * h);
    const Vec3<double> a_fd = (sp.velocity_world - sm.velocity_world) / (2 * h);
    EXPECT_TRUE(near(s.motion.twist.head<3>(), w_fd, 1e-6)) << "t = " << t;
    EXPECT_TRUE(near(s.motion.twist.tail<3>(), v_fd, 1e-6)) << "t = " << t;
    EXPECT_TRUE(near(s.motion.twist_dot, td_fd, 1e-6)) << "t = " << t;
    EXPECT_TRUE(near(s.acceleration_world, a_fd, 1e-6)) << "t = " << t;
    // The body acceleration of the origin is R^T a_world = v-dot + w x v.
    const Vec3<double> a_body = s.motion.twist_dot.tail<3>() + s.motion.twist.head<3>().cross(s.motion.twist.tail<3>());
    EXPECT_TRUE(near(a_body, s.motion.pose.R.transpose() * s.acceleration_world, 1e-12));
    worst_w = std::max(worst_w, gimbal::test::max_abs_diff(s.motion.twist.head<3>(), w_fd));
    worst_v = std::max(worst_v, gimbal::test::max_abs_diff(s.motion.twist.tail<3>(), v_fd));
    worst_a = std::max(worst_a, gimbal::test::max_abs_diff(s.motion.twist_dot, td_fd));
  }
  RecordProperty("worst_omega_fd_error", std::to_string(worst_w));
  RecordProperty("worst_twist_dot_fd_error", std::to_string(worst_a));
  std::printf("base motion FD errors: omega %.3g, v %.3g, twist_dot %.3g\n", worst_w, worst_v, worst_a);
  // The pose stays a rotation.
  const auto s = gen.sample(3.3);
  EXPECT_TRUE(near(s.motion.pose.R.transpose() * s.motion.pose.R, Mat3<double>::Identity(), 1e-14));
  EXPECT_NEAR(s.motion.pose.R.determinant(), 1.0, 1e-14);
}

// The tones sampled on the plant's RK4 half-step grid (8 kHz plant: 62.5 us) for 10 s are
// turned step by step; the same tones evaluated directly at every 97th time (a copy with no
// history) agree to 1e-11 of the amplitude sum: x, its rate and its acceleration.
TEST(BaseMotion, TonesTurnedStepByStepEqualTheDirectSum) {
  Rng rng(41);
  ToneSum fresh;
  fresh.generate(rng, 24, 80, 200, 0.03, 1);
  ToneSum seq = fresh;
  double ax = 0, axd = 0, axdd = 0;
  for (int k = 0; k < fresh.count; ++k) {
    const auto i = std::size_t(k);
    ax += fresh.amp[i];
    axd += fresh.amp[i] * fresh.omega[i];
    axdd += fresh.amp[i] * fresh.omega[i] * fresh.omega[i];
  }
  double worst = 0;
  for (std::int64_t k = 0; k <= 160'000; ++k) {
    const double t = double(k * 62'500) * 1e-9;
    const Signal a = seq.at(t);
    if (k % 97 != 0) continue;
    ToneSum direct = fresh;
    const Signal b = direct.at(t);
    worst = std::max({worst, std::abs(a.x - b.x) / ax, std::abs(a.xd - b.xd) / axd, std::abs(a.xdd - b.xdd) / axdd});
  }
  std::printf("tones turned vs direct over 10 s: worst %.3g of the amplitude sum\n", worst);
  EXPECT_LT(worst, 1e-11);
  // Going back in time, or jumping, evaluates directly.
  ToneSum direct = fresh;
  EXPECT_EQ(seq.at(0.5).x, direct.at(0.5).x);
  EXPECT_EQ(fresh.direct(0.5).x, direct.at(0.5).x);
  // direct() leaves a sequence alone: the same steps with direct() calls between them give the
  // same bits.
  ToneSum s1 = fresh, s2 = fresh;
  for (std::int64_t k = 0; k <= 1000; ++k) {
    const double t = double(k * 62'500) * 1e-9;
    if (k % 7 == 0) (void)s2.direct(t - 0.02);
    ASSERT_EQ(s1.at(t).xdd, s2.at(t).xdd) << k;
  }
}

// The float generator evaluates in double and rounds once: within a few float ulps of the
// double result, also at t = 100 s (no phase loss from float time).
TEST(BaseMotion, FloatMatchesDoubleForLongTimes) {
  const BaseMotionGenerator<double> gd(busy_config<double>(), 11);
  const BaseMotionGenerator<float> gf(busy_config<float>(), 11);
  for (double t : {0.25, 3.3, 37.1, 99.9}) {
    const auto d = gd.sample(t);
    const auto f = gf.sample(t);
    EXPECT_TRUE(near(f.motion.twist.cast<double>(), d.motion.twist, 2e-6)) << t;
    EXPECT_TRUE(near(f.motion.twist_dot.cast<double>(), d.motion.twist_dot, 2e-6)) << t;
    EXPECT_TRUE(near(f.motion.pose.R.cast<double>(), d.motion.pose.R, 2e-6)) << t;
  }
}

// Maneuvers do what they say: the yaw-rate step turns the vehicle by amplitude x (duration -
// ramp), the linear acceleration leaves it with velocity amplitude x (duration - ramp) along
// the direction, the swings vanish outside their window, the ramps are C2 at their joints.
TEST(BaseMotion, ManeuverOutcomes) {
  BaseMotionConfig<double> c;
  Maneuver<double> m;
  m.kind = ManeuverKind::yaw_rate_step;
  m.amplitude = 0.8;
  m.start_s = 1;
  m.duration_s = 2;
  m.ramp_s = 0.25;
  c.add(m);
  m.kind = ManeuverKind::linear_acceleration;
  m.amplitude = 9.81;
  m.direction = Vec3<double>(0, 3, 4);
  c.add(m);
  m.kind = ManeuverKind::roll_swing;
  m.amplitude = 0.3;
  m.frequency_hz = 2;
  m.start_s = 4;
  m.duration_s = 1;
  c.add(m);
  const BaseMotionGenerator<double> gen(c, 1);
  const auto before = gen.sample(0.999), after = gen.sample(3.5);
  EXPECT_TRUE(near(before.motion.pose.R, Mat3<double>::Identity(), 1e-15));
  const double yaw = 0.8 * (2 - 0.25);
  Mat3<double> Rz;
  Rz << std::cos(yaw), -std::sin(yaw), 0, std::sin(yaw), std::cos(yaw), 0, 0, 0, 1;
  EXPECT_TRUE(near(after.motion.pose.R, Rz, 1e-12));
  EXPECT_TRUE(near(after.velocity_world, Vec3<double>(0, 0.6, 0.8) * 9.81 * 1.75, 1e-12));
  EXPECT_NEAR(after.acceleration_world.norm(), 0.0, 1e-12);
  EXPECT_NEAR(gen.sample(2.0).acceleration_world.norm(), 9.81, 1e-12);  // full amplitude mid-window
  EXPECT_NEAR(gen.sample(2.0).motion.twist(2), 0.8, 1e-12);
  // Swing: zero rate and angle outside [4, 5], nonzero inside.
  for (double t : {3.99, 5.0, 5.5}) EXPECT_NEAR(gen.sample(t).motion.twist(0), 0.0, 1e-12) << t;
  EXPECT_GT(std::abs(gen.sample(4.5).motion.twist(0)), 0.1);
  // C2 at the ramp joints: the acceleration of the yaw rate (twist_dot z) is continuous.
  for (double t : {1.0, 1.25, 2.75, 3.0}) {
    const double e = 1e-7;
    EXPECT_NEAR(gen.sample(t - e).motion.twist_dot(2), gen.sample(t + e).motion.twist_dot(2), 1e-5) << t;
  }
}

// Vibration and gust rms: the time average of omega^2 over 20 s equals the requested rms^2
// (for tones with random frequencies the cross terms average out: tolerance 5%; for the 0.2 -
// 3 Hz gusts over 200 s, 15%).
TEST(BaseMotion, OnsetsSilenceVibrationAndGustsBeforeTheirStart) {
  BaseMotionConfig<double> c = busy_config<double>();
  c.maneuvers = {};
  const BaseMotionGenerator<double> gen(c, 3);
  const auto before = gen.sample(0.05);  // before both onsets: the vehicle sits still
  EXPECT_EQ(before.motion.twist.norm(), 0.0);
  EXPECT_EQ(before.motion.twist_dot.norm(), 0.0);
  const auto after = gen.sample(1.5);  // after both: moving
  EXPECT_GT(after.motion.twist.head<3>().norm(), 0.01);
}

TEST(BaseMotion, VibrationAndGustRms) {
  BaseMotionConfig<double> c;
  c.vibration.angular_rms = Vec3<double>(0.5, 0.2, 0.3);
  c.vibration.linear_rms = Vec3<double>(3, 2, 4);
  const BaseMotionGenerator<double> gen(c, 3);
  Vec3<double> sw = Vec3<double>::Zero(), sa = Vec3<double>::Zero();
  const int n = 200000;
  for (int k = 0; k < n; ++k) {
    const auto s = gen.sample(k * 1e-4);
    sw += s.motion.twist.head<3>().cwiseAbs2();
    sa += (s.motion.pose.R.transpose() * s.acceleration_world).cwiseAbs2();
  }
  const Vec3<double> w_rms = (sw / n).cwiseSqrt(), a_rms = (sa / n).cwiseSqrt();
  EXPECT_TRUE(near(w_rms, c.vibration.angular_rms, 0.05 * 0.5, 0.0)) << w_rms.transpose();
  EXPECT_TRUE(near(a_rms, c.vibration.linear_rms, 0.05 * 4, 0.0)) << a_rms.transpose();

  BaseMotionConfig<double> g;
  g.gust.angle_rms = Vec3<double>(0.05, 0.05, 0.05);
  const BaseMotionGenerator<double> gg(g, 4);
  double s_roll = 0;
  const int m = 20000;
  for (int k = 0; k < m; ++k) {
    const Mat3<double> R = gg.sample(k * 0.01).motion.pose.R;
    s_roll += std::pow(std::atan2(R(2, 1), R(2, 2)), 2);  // roll of the ZYX product (test only)
  }
  EXPECT_NEAR(std::sqrt(s_roll / m), 0.05, 0.15 * 0.05);
}

// ---- IMU, encoder, motor models ----------------------------------------------------------

template <typename T> class SensorTest : public ::testing::Test {};
#ifdef GIMBAL_SANITIZED_BUILD
// Under ASan+UBSan one scalar is enough (the memory checks need the code paths; each scalar
// costs CPU time to compile under the sanitizers); the release build runs both.
using Scalars = ::testing::Types<double>;
#else
using Scalars = ::testing::Types<float, double>;
#endif
TYPED_TEST_SUITE(SensorTest, Scalars, gimbal::test::ScalarNames);

// White noise: sigma = density sqrt(rate) per sample. 2e5 samples per axis: the std of the
// sample std is sigma / sqrt(2n) = 0.16% (tolerance 1%), the mean's is sigma / sqrt(n).
TYPED_TEST(SensorTest, ImuWhiteNoiseSigmaAndMean) {
  using S = TypeParam;
  ImuConfig<S> c;
  c.rate_hz = S(2000);
  c.gyro_bias_sigma = S(0);
  c.gyro_bias = Vec3<S>(S(0.01), S(-0.02), S(0.005));
  c.accel_bias_sigma = S(0);
  c.gyro_lsb = c.accel_lsb = S(0);
  ImuModel<S> imu(c, Rng(1));
  const double sg = 0.0028 * kPi / 180 * std::sqrt(2000.0), sa = 70e-6 * 9.80665 * std::sqrt(2000.0);
  EXPECT_NEAR(imu.gyro_sigma(), sg, 1e-7 * sg);  // the config holds the density in S
  const int n = 200000;
  std::vector<double> g[3], a[3];
  const Vec3<S> w(S(0.3), S(-0.1), S(1)), f(S(0), S(0), S(9.81));
  for (int k = 0; k < n; ++k) {
    const auto s = imu.measure(w, f, k);
    for (int i = 0; i < 3; ++i) {
      g[i].push_back(double(s.gyro(i)) - double(w(i)));
      a[i].push_back(double(s.accel(i)) - double(f(i)));
    }
  }
  for (int i = 0; i < 3; ++i) {
    const Moments mg = moments(g[i]), ma = moments(a[i]);
    // float rounding of the reading adds ~ulp(9.81) = 1e-6 to the accel: negligible against sigma.
    EXPECT_NEAR(std::sqrt(mg.var), sg, 0.01 * sg) << i;
    EXPECT_NEAR(std::sqrt(ma.var), sa, 0.01 * sa) << i;
    EXPECT_NEAR(mg.mean, double(c.gyro_bias(i)), 5 * sg / std::sqrt(n) + 1e-7) << i;
    EXPECT_NEAR(ma.mean, 0.0, 5 * sa / std::sqrt(n) + 2e-6) << i;
  }
}

// Initial bias ~ N(fixed, sigma^2) across seeds (1500 seeds x 3 axes: the std of the sample std
// is 1.1%, tolerance 6%), and the rate random walk: bias(T) - bias(0) ~ N(0, walk^2 T)
// (600 paths of T = 1 s at 500 Hz: std of the variance estimate 5.8%, tolerance 25%).
TYPED_TEST(SensorTest, ImuBiasDrawAndRandomWalk) {
  using S = TypeParam;
  ImuConfig<S> c;
  c.gyro_bias_sigma = S(0.01);
  c.gyro_bias = Vec3<S>(S(0.1), S(0), S(0));
  std::vector<double> b;
  double mean_x = 0;
  for (std::uint64_t seed = 0; seed < 1500; ++seed) {
    const ImuModel<S> imu(c, Rng(seed));
    mean_x += double(imu.gyro_bias()(0)) / 1500;
    for (int i = 1; i < 3; ++i) b.push_back(double(imu.gyro_bias()(i)));
    b.push_back(double(imu.gyro_bias()(0)) - 0.1);
  }
  EXPECT_NEAR(std::sqrt(moments(b).var), 0.01, 0.06 * 0.01);
  EXPECT_NEAR(mean_x, 0.1, 5 * 0.01 / std::sqrt(1500.0));

  ImuConfig<S> w;
  w.rate_hz = S(500);
  w.gyro_bias_sigma = S(0);
  w.gyro_noise_density = S(0);
  w.gyro_bias_walk = S(0.002);
  std::vector<double> d;
  for (std::uint64_t seed = 0; seed < 200; ++seed) {
    ImuModel<S> imu(w, Rng(seed + 1000));
    const Vec3<S> b0 = imu.gyro_bias();
    for (int k = 0; k < 500; ++k) imu.measure(Vec3<S>::Zero(), Vec3<S>::Zero(), k);
    for (int i = 0; i < 3; ++i) d.push_back(double(imu.gyro_bias()(i) - b0(i)));
  }
  const Moments md = moments(d);
  EXPECT_NEAR(md.var, 0.002 * 0.002 * 1.0, 0.25 * 0.002 * 0.002);
}

// Quantisation to the LSB (readings are integer multiples of it, within half an LSB of the
// truth) and saturation at the range, noise off.
TYPED_TEST(SensorTest, ImuQuantisationAndRange) {
  using S = TypeParam;
  ImuConfig<S> c;
  c.gyro_noise_density = c.accel_noise_density = S(0);
  c.gyro_bias_sigma = c.accel_bias_sigma = S(0);
  ImuModel<S> imu(c, Rng(2));
  const double lg = double(c.gyro_lsb), la = double(c.accel_lsb);
  // Readings are S: an integer count k times the LSB, rounded to S (float: |k| 2^-24 counts).
  const double count_tol = std::is_same_v<S, float> ? 1e-3 : 1e-9;
  Rng r(3);
  for (int k = 0; k < 1000; ++k) {
    const Vec3<S> w = Vec3<S>(S(r.uniform(-5, 5)), S(r.uniform(-5, 5)), S(r.uniform(-5, 5)));
    const Vec3<S> f = Vec3<S>(S(r.uniform(-50, 50)), S(r.uniform(-50, 50)), S(r.uniform(-50, 50)));
    const auto s = imu.measure(w, f, k);
    for (int i = 0; i < 3; ++i) {
      const double cg = double(s.gyro(i)) / lg, ca = double(s.accel(i)) / la;
      EXPECT_NEAR(cg, std::round(cg), count_tol);
      EXPECT_NEAR(ca, std::round(ca), count_tol);
      const double fl = std::is_same_v<S, float> ? 1.2e-7 : 1e-15;  // rounding of the reading to S
      EXPECT_LE(std::abs(double(s.gyro(i)) - double(w(i))), 0.5 * lg + fl * std::abs(double(w(i))));
      EXPECT_LE(std::abs(double(s.accel(i)) - double(f(i))), 0.5 * la + fl * std::abs(double(f(i))));
    }
  }
  const auto s = imu.measure(Vec3<S>(S(100), S(-100), S(0)), Vec3<S>(S(1000), S(0), S(0)), 0);
  EXPECT_NEAR(double(s.gyro(0)), 2000 * kPi / 180, lg);
  EXPECT_NEAR(double(s.gyro(1)), -2000 * kPi / 180, lg);
  EXPECT_NEAR(double(s.accel(0)), 16 * 9.80665, la);
}

TYPED_TEST(SensorTest, EncoderAndMotorLoss) {
  using S = TypeParam;
  EncoderConfig<S> e;
  const double lsb = 2 * kPi / 16384;
  Rng r(4);
  for (int k = 0; k < 1000; ++k) {
    const double q = r.uniform(-4, 4);
    const double p = double(e.quantise(S(q)));
    EXPECT_LE(std::abs(p - q), 0.5 * lsb + 1e-6 * std::abs(q));
    EXPECT_NEAR(p / lsb, std::round(p / lsb), 1e-3);
  }
  e.counts_per_rev = 0;
  EXPECT_EQ(e.quantise(S(0.123456)), S(0.123456));
  MotorConfig<S> m;
  m.viscous = S(0.01);
  m.coulomb = S(0.02);
  m.cogging = S(0.005);
  m.cogging_cycles = 12;
  EXPECT_NEAR(double(m.loss(S(0), S(10))), 0.1 + 0.02 * std::tanh(500.0), 1e-6);
  EXPECT_NEAR(double(m.loss(S(kPi / 24), S(0))), 0.005, 1e-6);  // sin(12 pi / 24) = 1
  EXPECT_NEAR(double(m.loss(S(0), S(-0.02))), -0.0002 - 0.02 * std::tanh(1.0), 1e-6);
}

// ---- Model perturbation ------------------------------------------------------------------

// 300 draws: every principal moment within (1 +- f) of nominal (before the triangle
// clamp, which only lowers), the extremes come within 2% of the bounds, the triangle
// inequality holds, masses within (1 +- mass_fraction); geometry unchanged without COM offset.
TEST(Perturb, InertiaAndMassBounds) {
  const Model<double, 3> nominal = gimbal_model();
  MismatchConfig<double> c;
  c.mass_fraction = 0.1;
  Rng r(5);
  double lo = 10, hi = 0;
  Data<double, 3> dn, dp;
  const Vec3<double> q(0.3, -0.2, 0.5);
  const SE3<double> tool_nominal = forward_kinematics(nominal, dn, q);
  for (int k = 0; k < 300; ++k) {
    const Model<double, 3> m = perturb_model(nominal, c, r);
    for (int i = 0; i < 3; ++i) {
      const Vec3<double> I = m.inertia.col(i);
      for (int a = 0; a < 3; ++a) {
        const double ratio = I(a) / nominal.inertia(a, i);
        EXPECT_LE(ratio, 1.2 + 1e-12);
        EXPECT_GT(ratio, 0.0);
        lo = std::min(lo, ratio);
        hi = std::max(hi, ratio);
        EXPECT_LE(I(a), I.sum() - I(a) + 1e-18) << "triangle inequality";
      }
      EXPECT_GE(I.minCoeff(), 0.8 * nominal.inertia.col(i).minCoeff() - 1e-18);
      const double mr = m.mass(i) / nominal.mass(i);
      EXPECT_LE(std::abs(mr - 1), 0.1 + 1e-12);
    }
    EXPECT_TRUE(near(forward_kinematics(m, dp, q).p, tool_nominal.p, 1e-14));
    EXPECT_TRUE(std::isfinite(m.joint_inertia[0](0, 0)));  // finalised
  }
  EXPECT_LT(lo, 0.82);
  EXPECT_GT(hi, 1.18);
}

// COM offset: the tool pose and the joint axes (body Jacobian) do not move; each link's COM
// (world) moves by at most com_offset_m per component, and gravity torques change.
TEST(Perturb, ComOffsetKeepsGeometry) {
  const Model<double, 3> nominal = gimbal_model();
  MismatchConfig<double> c;
  c.inertia_fraction = 0;
  c.com_offset_m = 0.004;
  Rng r(6);
  Data<double, 3> dn, dp;
  const Vec3<double> q(0.4, 0.3, -0.6);
  forward_kinematics(nominal, dn, q);
  body_jacobian(nominal, dn);
  const Vec3<double> g_nominal = gravity_torque(nominal, dn, Mat3<double>::Identity(), q);
  double moved = 0, dg = 0;
  for (int k = 0; k < 50; ++k) {
    const Model<double, 3> m = perturb_model(nominal, c, r);
    forward_kinematics(m, dp, q);
    body_jacobian(m, dp);
    EXPECT_TRUE(near(dp.tool.p, dn.tool.p, 1e-14));
    EXPECT_TRUE(near(dp.tool.R, dn.tool.R, 1e-14));
    EXPECT_TRUE(near(dp.body_jacobian, dn.body_jacobian, 1e-13));
    forward_kinematics(nominal, dn, q);
    for (int i = 0; i < 3; ++i) {
      const auto j = std::size_t(i);
      const Vec3<double> cn = dn.link[j].act(nominal.joint_first_moment.col(i) / nominal.mass(i));
      const Vec3<double> cp = dp.link[j].act(m.joint_first_moment.col(i) / m.mass(i));
      // The offset is drawn in {i}; the world shift has the same norm.
      EXPECT_LE((cp - cn).norm(), std::sqrt(3.0) * 0.004 + 1e-12);
      moved = std::max(moved, (cp - cn).norm());
    }
    dg = std::max(dg, (gravity_torque(m, dp, Mat3<double>::Identity(), q) - g_nominal).norm());
  }
  EXPECT_GT(moved, 0.004);  // some draw moved a COM by more than one component's bound
  EXPECT_GT(dg, 1e-3);
}

// ---- Exact tool motion --------------------------------------------------------------------

// Analytic joint trajectory q(t) = q0 + a sin(w t + phi) on the busy base motion: the tool
// acceleration of tool_motion vs the 4th-order central second difference of the world position
// of the tool (h = 1e-4 s; truncation (w h)^4 / 90 ~ 3e-6 relative at 200 Hz), the twist vs
// central differences of the pose, twist_dot vs those of the twist.
TEST(ToolMotion, MatchesFiniteDifferences) {
  const Model<double, 3> model = gimbal_model();
  const BaseMotionGenerator<double> gen(busy_config<double>(), 8);
  Data<double, 3> data;
  const Vec3<double> q0(0.2, -0.3, 0.4), a(0.5, 0.3, 0.6), w(7, 11, 13), ph(0.1, 0.7, 2.0);
  const auto traj = [&](double t, Vec3<double>& q, Vec3<double>& qd, Vec3<double>& qdd) {
    for (int i = 0; i < 3; ++i) {
      q(i) = q0(i) + a(i) * std::sin(w(i) * t + ph(i));
      qd(i) = a(i) * w(i) * std::cos(w(i) * t + ph(i));
      qdd(i) = -a(i) * w(i) * w(i) * std::sin(w(i) * t + ph(i));
    }
  };
  const auto motion = [&](double t) {
    Vec3<double> q, qd, qdd;
    traj(t, q, qd, qdd);
    return tool_motion(model, data, gen.at(t), q, qd, qdd);
  };
  for (double t : {0.3, 1.2, 2.2, 3.8}) {
    const double h = 1e-4;
    const auto m0 = motion(t);
    const Vec3<double> p_m2 = motion(t - 2 * h).pose_world.p, p_m1 = motion(t - h).pose_world.p,
                       p_p1 = motion(t + h).pose_world.p, p_p2 = motion(t + 2 * h).pose_world.p;
    const Vec3<double> a_fd = (-p_p2 + 16 * p_p1 - 30 * m0.pose_world.p + 16 * p_m1 - p_m2) / (12 * h * h);
    EXPECT_TRUE(near(m0.acceleration_world, a_fd, 2e-5)) << "t = " << t;
    EXPECT_TRUE(near(m0.specific_force, m0.pose_world.R.transpose() * (a_fd - model.gravity), 2e-5));
    const double e = 1e-6;
    const auto mm = motion(t - e), mp = motion(t + e);
    EXPECT_TRUE(near(m0.twist.head<3>(), rate_from_poses(mm.pose_world.R, mp.pose_world.R, e), 1e-6));
    EXPECT_TRUE(near(m0.twist.tail<3>(), m0.pose_world.R.transpose() * (mp.pose_world.p - mm.pose_world.p) / (2 * e), 1e-6));
    EXPECT_TRUE(near(m0.twist_dot, (mp.twist - mm.twist) / (2 * e), 1e-6));
  }
}

// A generic instantiation (N = 2, float) of perturbation and tool motion compiles and runs.
TEST(ToolMotion, GenericNTwoFloat) {
  Model<float, 2> m;
  m.mass << 0.2f, 0.1f;
  m.inertia.setConstant(1e-4f);
  m.screw.col(0) << 0, 0, 1, 0, 0, 0;
  m.screw.col(1) << 1, 0, 0, 0, 0.02f, 0;
  m.home[1].p = Vec3<float>(0.05f, 0, 0);
  m.finalize();
  Rng r(1);
  const Model<float, 2> p = perturb_model(m, MismatchConfig<float>{}, r);
  Data<float, 2> d;
  const auto t = tool_motion(p, d, BaseMotion<float>{}, Eigen::Vector2f(0.1f, 0.2f), Eigen::Vector2f::Zero(),
                             Eigen::Vector2f::Zero());
  // At rest on a fixed base the accelerometer reads -g rotated into the tool: |f| = 9.81.
  EXPECT_NEAR(double(t.specific_force.norm()), 9.81, 1e-5);
}

}  // namespace
}  // namespace gimbal::sim
