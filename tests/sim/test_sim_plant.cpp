// The plant simulation: conservation laws, exact kinematic outputs, determinism, sensor
// statistics and timing, motor and fault behaviour, and a PD loop through the hal:: interfaces.
#include "../core/test_support.hpp"
#include "core/dynamics.hpp"
#include "host/urdf_model.hpp"
#include "sim/plant/perturb.hpp"
#include "sim/plant/plant.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>
#include <type_traits>
#include <vector>

// ---- heap counter for the freestanding run ---------------------------------------------------
// The replaced operators forward to malloc/free; GCC's inliner then pairs `delete` with
// `malloc` and reports a mismatch that is not one.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
namespace {
std::atomic<long> g_news{0};
}
void* operator new(std::size_t n) {
  ++g_news;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  ++g_news;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace gimbal::sim {
namespace freestanding {
int run_plant(const Model<float, 3>& nominal);
}
namespace {

using gimbal::test::near;
constexpr hal::TimeNs kMs = 1000000;

Model<double, 3> gimbal_model() {
  return host::load_urdf_file(std::string(GIMBAL_SOURCE_DIR) + "/sim/models/gimbal_yrp.urdf").model<3>();
}

template <typename S> Model<S, 3> gimbal_model_as() { return gimbal_model().template cast<S>(); }

template <typename S> constexpr bool is_float = std::is_same_v<S, float>;

template <typename T> class PlantTest : public ::testing::Test {};
#ifdef GIMBAL_SANITIZED_BUILD
// Under ASan+UBSan one scalar is enough (the memory checks need the code paths; each scalar
// costs CPU time to compile under the sanitizers); the release build runs both.
using Scalars = ::testing::Types<double>;
#else
using Scalars = ::testing::Types<float, double>;
#endif
TYPED_TEST_SUITE(PlantTest, Scalars, gimbal::test::ScalarNames);

/// A quiet plant: fixed level base, ideal sensors, ideal motors, no end stops.
template <typename S, int N> PlantConfig<S, N> quiet_config() {
  PlantConfig<S, N> c;
  c.imu.gyro_noise_density = c.imu.accel_noise_density = S(0);
  c.imu.gyro_bias_sigma = c.imu.accel_bias_sigma = S(0);
  c.imu.gyro_lsb = c.imu.accel_lsb = S(0);
  c.encoder.counts_per_rev = 0;
  c.hard_stop.enabled = false;
  return c;
}

// ---- conservation ---------------------------------------------------------------------------

// Fixed base at rest, gravity on, no friction, zero torque (drives disabled), from a nonzero
// state: |E(t) - E(0)| over 5 s (1 kHz advance, 4 kHz RK4) relative to the initial kinetic
// energy below 1e-8 in double and 5e-4 in float (float state rounding, ~1e-7 per step,
// accumulates over 20000 steps; measured 9.1e-5, 6.8e-11 in double). Negative control: the model's own viscous friction on loses
// more than half of it, and never gains more than the bound.
TYPED_TEST(PlantTest, EnergyConservationAndFrictionLoss) {
  using S = TypeParam;
  const double bound = is_float<S> ? 5e-4 : 1e-8;
  Model<S, 3> m = gimbal_model_as<S>();
  const Model<S, 3> with_friction = m;
  m.viscous.setZero();
  m.coulomb.setZero();
  m.finalize();
  const VecN<S, 3> q0(S(0.3), S(0.5), S(-0.7)), qd0(S(3), S(-4), S(5));
  PlantSimulation<S, 3> plant(m, quiet_config<S, 3>());
  plant.reset(q0, qd0);
  const double e0 = plant.energy();
  double ke0 = 0;
  {
    Data<S, 3> d;
    const MatN<S, 3> M = mass_matrix(m, d, q0);
    ke0 = 0.5 * double(qd0.dot(M * qd0));
  }
  // The energy's kinetic part is computed from link twists, independent of M: check it once.
  {
    PlantSimulation<S, 3> still(m, quiet_config<S, 3>());
    still.reset(q0, VecN<S, 3>::Zero());
    EXPECT_NEAR(e0 - still.energy(), ke0, (is_float<S> ? 1e-6 : 1e-13) * ke0);
  }
  double drift = 0;
  for (int k = 0; k < 5000; ++k) {
    plant.advance(kMs);
    drift = std::max(drift, std::abs(plant.energy() - e0));
  }
  ::testing::Test::RecordProperty("relative_energy_drift", std::to_string(drift / ke0));
  std::printf("relative energy drift %.3g\n", drift / ke0);
  EXPECT_LT(drift / ke0, bound) << "E0 = " << e0 << ", KE0 = " << ke0;
  EXPECT_GT(plant.qd().norm(), S(0.5));  // still moving: the test exercised the dynamics

  PlantSimulation<S, 3> damped(with_friction, quiet_config<S, 3>());
  damped.reset(q0, qd0);
  double prev = damped.energy(), gain = 0;
  for (int k = 0; k < 5000; ++k) {
    damped.advance(kMs);
    const double e = damped.energy();
    gain = std::max(gain, e - prev);
    prev = e;
  }
  EXPECT_LT(prev, e0 - 0.5 * ke0);
  EXPECT_LT(gain, bound * ke0);
}

// N = 1 pendulum built by hand: the small-oscillation period 2 pi sqrt(I_pivot / (m g l)) from
// the zero crossings of q over 10 periods (amplitude 0.01 rad: the finite-amplitude correction
// theta^2/16 ~ 6e-6); relative tolerance 1e-4 double, 1e-3 float. Shows the templates are generic.
TYPED_TEST(PlantTest, PendulumPeriodN1) {
  using S = TypeParam;
  Model<S, 1> m;
  const double mass = 0.1, l = 0.1, Iyy = 2e-5;
  m.mass << S(mass);
  m.inertia.col(0) << S(1e-5), S(Iyy), S(1e-5);
  m.screw.col(0) << S(0), S(1), S(0), S(-l), S(0), S(0);  // axis along y through (0, 0, l) in {1}
  m.home[0].p = Vec3<S>(S(0), S(0), S(-l));
  m.finalize();
  PlantSimulation<S, 1> plant(m, quiet_config<S, 1>());
  plant.reset(VecN<S, 1>(S(0.01)), VecN<S, 1>::Zero());
  const double T = 2 * gimbal::test::kPi * std::sqrt((Iyy + mass * l * l) / (mass * 9.81 * l));
  std::vector<double> crossings;
  double prev_q = double(plant.q()(0)), prev_t = 0;
  while (crossings.size() < 21 && plant.now_s() < 30 * T) {
    plant.advance(kMs / 4);
    const double qn = double(plant.q()(0)), tn = plant.now_s();
    if ((prev_q < 0) != (qn < 0)) crossings.push_back(prev_t + (tn - prev_t) * prev_q / (prev_q - qn));
    prev_q = qn;
    prev_t = tn;
  }
  ASSERT_EQ(crossings.size(), 21u);
  const double measured = (crossings[20] - crossings[0]) / 10;
  EXPECT_NEAR(measured / T, 1.0, is_float<S> ? 1e-3 : 1e-4) << "T = " << T;
}

// ---- exact outputs --------------------------------------------------------------------------

// The plant's tool_specific_force against the second central difference of tool_pose_world().p
// along the simulated trajectory (h = 125 us, one plant step; base with gusts and a linear
// acceleration maneuver, gimbal swinging under gravity, joint friction off: the Coulomb sign()
// jump of qdd would spoil the differences); tool_rate_body against the difference of the
// attitudes. Double only (the difference of float positions is noise).
TEST(PlantOutputs, SpecificForceAndRateMatchTrajectory) {
  PlantConfig<double, 3> c = quiet_config<double, 3>();
  c.base.gust.angle_rms = Vec3<double>(0.05, 0.05, 0.05);
  c.base.gust.linear_rms = Vec3<double>(1, 1, 1);
  Maneuver<double> m;
  m.kind = ManeuverKind::linear_acceleration;
  m.amplitude = 5;
  m.direction = Vec3<double>(1, -1, 2);
  m.start_s = 0.2;
  m.duration_s = 1;
  c.base.add(m);
  Model<double, 3> model = gimbal_model();
  model.coulomb.setZero();
  model.finalize();
  PlantSimulation<double, 3> plant(model, c);
  plant.reset(Vec3<double>(0.2, 0.3, -0.4), Vec3<double>(1, -2, 2));
  const hal::TimeNs h = 125000;
  const double hs = 125e-6;
  std::vector<Vec3<double>> p, f, w, a;
  std::vector<Mat3<double>> R;
  for (int k = 0; k < 8000; ++k) {
    plant.advance(h);
    p.push_back(plant.tool_pose_world().p);
    R.push_back(plant.tool_pose_world().R);
    f.push_back(plant.tool_specific_force());
    w.push_back(plant.tool_rate_body());
    a.push_back(plant.tool().acceleration_world);
  }
  double worst = 0, scale = 0, worst_w = 0;
  for (std::size_t k = 100; k + 1 < p.size(); k += 37) {
    const Vec3<double> a_fd = (p[k + 1] - 2 * p[k] + p[k - 1]) / (hs * hs);
    const Vec3<double> f_fd = R[k].transpose() * (a_fd - Vec3<double>(0, 0, -9.81));
    worst = std::max(worst, (f_fd - f[k]).norm());
    scale = std::max(scale, f[k].norm());
    EXPECT_TRUE(near(R[k] * f[k] + Vec3<double>(0, 0, -9.81), a[k], 1e-12));
    const Vec3<double> w_fd = so3::log<double>(R[k - 1].transpose() * R[k + 1]) / (2 * hs);
    worst_w = std::max(worst_w, (w_fd - w[k]).norm());
  }
  RecordProperty("specific_force_fd_error", std::to_string(worst));
  std::printf("specific force FD error %.3g (scale %.3g), rate FD error %.3g\n", worst, scale, worst_w);
  EXPECT_LT(worst, 2e-5 * scale) << "scale " << scale;  // measured 1.4e-7 relative
  EXPECT_LT(worst_w, 1e-4);
}

// ---- determinism ----------------------------------------------------------------------------

template <typename S> PlantConfig<S, 3> busy_config(std::uint64_t seed) {
  PlantConfig<S, 3> c;
  c.seed = seed;
  c.base.vibration.angular_rms = Vec3<S>(S(0.3), S(0.3), S(0.3));
  c.base.vibration.linear_rms = Vec3<S>(S(3), S(3), S(3));
  c.base.gust.angle_rms = Vec3<S>(S(0.03), S(0.03), S(0.03));
  c.base.gust.linear_rms = Vec3<S>(S(0.5), S(0.5), S(0.5));
  Maneuver<S> m;
  m.kind = ManeuverKind::roll_swing;
  m.amplitude = S(0.2);
  m.frequency_hz = S(1);
  m.duration_s = S(2);
  c.base.add(m);
  c.imu.latency_s = S(0.0012);
  c.imu.gyro_bias_walk = S(1e-4);
  for (auto& mc : c.motor) {
    mc.bandwidth_hz = S(200);
    mc.coulomb = S(0.002);
    mc.cogging = S(0.001);
  }
  return c;
}

template <typename S> struct Trace {
  std::vector<S> q;
  std::vector<S> imu;
  std::vector<hal::TimeNs> stamps;
};

template <typename S> Trace<S> run_busy(std::uint64_t seed, int ticks) {
  Trace<S> tr;
  Rng r(seed);
  PlantSimulation<S, 3> plant(perturb_model(gimbal_model_as<S>(), MismatchConfig<S>{}, r), busy_config<S>(seed));
  plant.reset(VecN<S, 3>(S(0.1), S(0.1), S(-0.2)), VecN<S, 3>::Zero());
  plant.drives().enable();
  hal::JointStates<S, 3> js;
  hal::ImuSample<S> s;
  for (int k = 0; k < ticks; ++k) {
    plant.drives().read(js);
    VecN<S, 3> tau;
    for (int i = 0; i < 3; ++i) tau(i) = S(-3) * js[std::size_t(i)].position - S(0.05) * js[std::size_t(i)].velocity;
    plant.drives().command_torque(tau);
    plant.advance(kMs);
    for (int i = 0; i < 3; ++i) tr.q.push_back(plant.q()(i));
    if (plant.imu().read(s)) {
      for (int i = 0; i < 3; ++i) {
        tr.imu.push_back(s.gyro(i));
        tr.imu.push_back(s.accel(i));
      }
      tr.stamps.push_back(s.timestamp_ns);
    }
  }
  return tr;
}

TYPED_TEST(PlantTest, SameSeedBitIdenticalDifferentSeedDifferent) {
  using S = TypeParam;
  const Trace<S> a = run_busy<S>(21, 500), b = run_busy<S>(21, 500), c = run_busy<S>(22, 500);
  ASSERT_EQ(a.q.size(), b.q.size());
  ASSERT_EQ(a.imu.size(), b.imu.size());
  ASSERT_GT(a.imu.size(), 2000u);
  EXPECT_EQ(std::memcmp(a.q.data(), b.q.data(), a.q.size() * sizeof(S)), 0);
  EXPECT_EQ(std::memcmp(a.imu.data(), b.imu.data(), a.imu.size() * sizeof(S)), 0);
  EXPECT_EQ(a.stamps, b.stamps);
  ASSERT_EQ(a.imu.size(), c.imu.size());
  std::size_t same = 0;
  for (std::size_t k = 0; k < a.imu.size(); ++k) same += a.imu[k] == c.imu[k];
  EXPECT_LT(same, a.imu.size() / 20);
  EXPECT_NE(a.q.back(), c.q.back());
}

// ---- IMU in the plant -----------------------------------------------------------------------

// Zero gravity, fixed base, joints at rest: the truth is exactly zero rate and zero specific
// force, so the readings are bias + white noise. 20000 samples at 1 kHz: sample std within 3%
// of density sqrt(rate) (std error 0.5%), mean within 5 sigma / sqrt(n) of the drawn bias.
TYPED_TEST(PlantTest, ImuStatisticsAtRest) {
  using S = TypeParam;
  Model<S, 3> m = gimbal_model_as<S>();
  m.gravity.setZero();
  PlantConfig<S, 3> c;
  c.imu.gyro_lsb = c.imu.accel_lsb = S(0);
  c.imu.gyro_bias_sigma = S(0.01);
  c.seed = 77;
  PlantSimulation<S, 3> plant(m, c);
  plant.reset(VecN<S, 3>(S(0.2), S(0.1), S(0.3)), VecN<S, 3>::Zero());
  const Vec3<double> bias = plant.imu_model().gyro_bias().template cast<double>();
  EXPECT_GT(bias.norm(), 1e-3);  // drawn from the seed
  hal::ImuSample<S> s;
  const int n = 20000;
  Vec3<double> sum = Vec3<double>::Zero(), sum2 = Vec3<double>::Zero(), asum = Vec3<double>::Zero();
  int got = 0;
  for (int k = 0; k < n; ++k) {
    plant.advance(kMs);
    ASSERT_TRUE(plant.imu().read(s));
    ASSERT_EQ(s.timestamp_ns, plant.now_ns());
    const Vec3<double> g = s.gyro.template cast<double>() - bias;
    sum += g;
    sum2 += g.cwiseAbs2();
    asum += s.accel.template cast<double>() - plant.imu_model().accel_bias().template cast<double>();
    ++got;
  }
  EXPECT_TRUE((plant.q() == VecN<S, 3>(S(0.2), S(0.1), S(0.3))));  // nothing moved
  const double sigma = 0.0028 * gimbal::test::kPi / 180 * std::sqrt(1000.0);
  const Vec3<double> mean = sum / got;
  const Vec3<double> sd = (sum2 / got - mean.cwiseAbs2()).cwiseSqrt();
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(sd(i), sigma, 0.03 * sigma) << i;
    EXPECT_NEAR(mean(i), 0.0, 5 * sigma / std::sqrt(double(n))) << i;
  }
  const double sa = 70e-6 * 9.80665 * std::sqrt(1000.0);
  EXPECT_LT((asum / got).norm(), 5 * std::sqrt(3.0) * sa / std::sqrt(double(n)));
}

// Sample instants on the IMU grid (here 1.6 kHz: not a multiple of the 8 kHz plant step, so
// a step lands on each instant), delivered exactly latency later: after every advance the
// newest readable sample is the last instant <= now - latency. The reading is the truth at its
// instant (noise off): it equals the truth the plant reported when it was taken.
TEST(PlantImu, GridAndLatency) {
  PlantConfig<double, 3> c = quiet_config<double, 3>();
  c.imu.rate_hz = 1600;
  c.imu.latency_s = 0.0023;
  c.base.gust.angle_rms = Vec3<double>(0.1, 0.1, 0.1);
  PlantSimulation<double, 3> plant(gimbal_model(), c);
  plant.reset(Vec3<double>(0.1, 0.2, 0.3), Vec3<double>(1, 1, 1));
  hal::ImuSample<double> s;
  const double period = 1e9 / 1600;
  std::vector<std::pair<hal::TimeNs, Vec3<double>>> truth;
  int reads = 0;
  for (int k = 0; k < 400; ++k) {
    // Step with the plant step so the truth at every sample instant is observed.
    for (int j = 0; j < 8; ++j) {
      plant.advance(125000);
      truth.emplace_back(plant.now_ns(), plant.tool_rate_body());
    }
    const bool fresh = plant.imu().read(s);
    const double latest = std::floor((double(plant.now_ns()) - 2.3e6) / period);
    if (latest < 1) {
      EXPECT_FALSE(fresh);
      continue;
    }
    ASSERT_TRUE(fresh) << k;
    ++reads;
    EXPECT_EQ(s.timestamp_ns, hal::TimeNs(std::llround(latest * period))) << k;
    EXPECT_TRUE(s.valid);
    EXPECT_FALSE(plant.imu().read(s));  // nothing new until the next delivery
  }
  EXPECT_GT(reads, 390);
  // Samples on a non-step instant (e.g. 625 us) vs the truth there: one more plant with the
  // IMU at 1.6 kHz and advance(625 us) so the instants are observable.
  PlantSimulation<double, 3> p2(gimbal_model(), [&] {
    auto cc = c;
    cc.imu.latency_s = 0;
    return cc;
  }());
  p2.reset(Vec3<double>(0.1, 0.2, 0.3), Vec3<double>(1, 1, 1));
  for (int k = 0; k < 100; ++k) {
    p2.advance(625000);
    ASSERT_TRUE(p2.imu().read(s));
    EXPECT_EQ(s.timestamp_ns, p2.now_ns());
    EXPECT_TRUE(near(s.gyro, p2.tool_rate_body(), 1e-15));
    EXPECT_TRUE(near(s.accel, p2.tool_specific_force(), 1e-15));
  }
}

// ---- encoder, motor -------------------------------------------------------------------------

// Positions are whole counts within half a count of the truth; the velocity is the difference
// of the last two positions over their interval.
TYPED_TEST(PlantTest, EncoderQuantisation) {
  using S = TypeParam;
  PlantConfig<S, 3> c = quiet_config<S, 3>();
  c.encoder.counts_per_rev = 4096;
  const double lsb = 2 * gimbal::test::kPi / 4096;
  PlantSimulation<S, 3> plant(gimbal_model_as<S>(), c);
  plant.reset(VecN<S, 3>(S(0.1), S(0.2), S(0.3)), VecN<S, 3>(S(2), S(-1), S(3)));
  hal::JointStates<S, 3> js, prev;
  plant.drives().read(js);
  EXPECT_FALSE(js[0].valid);  // no reply before the first advance
  plant.advance(kMs);
  plant.drives().read(prev);
  const double count_tol = is_float<S> ? 2e-3 : 1e-9;
  for (int k = 0; k < 300; ++k) {
    plant.advance(kMs);
    plant.drives().read(js);
    for (int i = 0; i < 3; ++i) {
      const auto j = std::size_t(i);
      const double pos = double(js[j].position), qt = double(plant.q()(i));
      EXPECT_NEAR(pos / lsb, std::round(pos / lsb), count_tol);
      EXPECT_LE(std::abs(pos - qt), 0.5 * lsb * (1 + 1e-5));
      EXPECT_NEAR(double(js[j].velocity), (pos - double(prev[j].position)) / 1e-3, is_float<S> ? 1e-3 : 1e-9);
      EXPECT_EQ(js[j].timestamp_ns, plant.now_ns());
      EXPECT_TRUE(js[j].valid);
      EXPECT_EQ(js[j].temperature, S(40));
    }
    prev = js;
  }
}

// First-order torque lag: tau(t) = c (1 - exp(-2 pi f t)), 63.2% at t = 1 / (2 pi f), within
// 2e-3 c (RK4 error of the linear lag at 2 pi f h = 0.39 and float rounding); the applied
// torque is clamped at the torque limit.
TYPED_TEST(PlantTest, MotorLagAndTorqueLimit) {
  using S = TypeParam;
  PlantConfig<S, 3> c = quiet_config<S, 3>();
  const double f = 50;
  for (auto& mc : c.motor) mc.bandwidth_hz = S(f);
  c.motor[2].torque_limit = S(0.05);
  Model<S, 3> m = gimbal_model_as<S>();
  m.gravity.setZero();
  PlantSimulation<S, 3> plant(m, c);
  plant.reset(VecN<S, 3>::Zero(), VecN<S, 3>::Zero());
  ASSERT_TRUE(plant.drives().enable());
  const double cmd = 0.01;
  plant.drives().command_torque(VecN<S, 3>(S(cmd), S(-cmd), S(10)));
  EXPECT_EQ(plant.command()(2), S(0.05));
  const double tau_c = 1 / (2 * gimbal::test::kPi * f);
  double worst = 0, at_tau = 0;
  hal::JointStates<S, 3> js;
  for (int k = 1; k <= 160; ++k) {
    plant.advance(125000);
    const double t = plant.now_s();
    const double expect = cmd * (1 - std::exp(-t / tau_c));
    worst = std::max(worst, std::abs(double(plant.motor_torque()(0)) - expect));
    worst = std::max(worst, std::abs(double(plant.motor_torque()(1)) + expect));
    if (std::abs(t - tau_c) < 62.5e-6) at_tau = double(plant.motor_torque()(0)) / cmd;
  }
  EXPECT_LT(worst, 2e-3 * cmd);
  // t = 3.125 ms is the step nearest tau = 3.183 ms: 1 - exp(-3.125 / 3.183) = 0.6254.
  EXPECT_NEAR(at_tau, 1 - std::exp(-3.125e-3 / tau_c), 2e-3);
  EXPECT_NEAR(at_tau, 0.632, 0.01);
  plant.drives().read(js);
  EXPECT_NEAR(double(js[2].torque), 0.05 * (1 - std::exp(-0.02 / tau_c)), 1e-4 * 0.05);  // 20 ms
  EXPECT_LE(double(plant.motor_torque()(2)), 0.05 * (1 + 1e-6));
  plant.drives().disable();
  plant.advance(kMs);
  EXPECT_TRUE((plant.motor_torque() == VecN<S, 3>::Zero()));
}

// The plant's step: RK4 at 2 to 16 kHz against a 64 kHz reference on a run with everything
// that sets the step (rotor vibration to 200 Hz, a 1 kHz torque loop, the joints' smoothed
// Coulomb friction, a torque command changing every millisecond): the tool's orientation over
// 0.5 s. The default (4 kHz) must stay within 1e-3 deg, a twentieth of the smallest pointing
// error a shipped scenario reports (0.05 deg), and the error must fall as RK4's (fourth order:
// by 16 per halving; at least 8 asked) once the step resolves the vibration. Measured: 2.4e-3,
// 5.6e-4, 2.3e-4, 7.6e-6 and 5.6e-7 deg at 2, 3, 4, 8 and 16 kHz.
TEST(PlantRate, ConvergesToAFineReference) {
  const auto run = [](double rate_hz) {
    PlantConfig<double, 3> c = quiet_config<double, 3>();
    c.rate_hz = rate_hz;
    c.base.vibration.angular_rms = Vec3<double>(0.03, 0.03, 0.015);
    c.base.vibration.linear_rms = Vec3<double>(1, 1, 2);
    for (auto& mc : c.motor) mc.bandwidth_hz = 1000;
    PlantSimulation<double, 3> plant(gimbal_model(), c);
    plant.reset(VecN<double, 3>(0.1, -0.2, 0.3), VecN<double, 3>::Zero());
    EXPECT_EQ(plant.step_ns(), std::llround(1e9 / rate_hz));  // not shortened for this model
    EXPECT_TRUE(plant.drives().enable());
    std::vector<Mat3<double>> R;
    for (int k = 0; k < 500; ++k) {
      const double t = 1e-3 * k;
      plant.drives().command_torque(VecN<double, 3>(0.05 * std::sin(31 * t) + 0.02 * std::sin(700 * t),
                                                    0.04 * std::sin(230 * t + 1), -0.03 * std::cos(97 * t)));
      plant.advance(kMs);
      R.push_back(plant.tool_pose_world().R);
    }
    return R;
  };
  const std::vector<Mat3<double>> ref = run(64000);
  const auto difference_deg = [&](double hz) {
    const std::vector<Mat3<double>> r = run(hz);
    double worst = 0;
    for (std::size_t k = 0; k < ref.size(); ++k)
      worst = std::max(worst, so3::log<double>(Mat3<double>(ref[k].transpose() * r[k])).norm());
    std::printf("%6.0f Hz: max tool orientation difference %.3g deg\n", hz, worst * 180 / gimbal::test::kPi);
    return worst * 180 / gimbal::test::kPi;
  };
  const double at_default = difference_deg(PlantConfig<double, 3>{}.rate_hz);
  const double at_8k = difference_deg(8000), at_16k = difference_deg(16000);
  EXPECT_LT(at_default, 1e-3);
  EXPECT_GT(at_8k / at_16k, 8.0);
  EXPECT_GT(at_default, at_8k);  // the comparison can see the step
}

// A light model (the 3-axis gimbal at 1/1000 of its mass: a 0.3 g camera, effective inertias
// ~3e-7 kg m^2) makes the smoothed friction and the end stops stiff: lambda ~ 7e5 /s, where RK4
// at 4 kHz (lambda h ~ 170) is unstable. The plant shortens its step to 1.5 / lambda: swung at
// 2 rad/s, friction stops the joints within a millisecond and they stay stopped (they creep at
// 4e-4 rad/s, the smoothed friction's slip under gravity); at the nominal step they chatter at
// 0.8 rad/s.
TEST(PlantRate, ShortensTheStepForAStiffLightModel) {
  Model<double, 3> m = gimbal_model();
  m.mass *= 1e-3;
  m.inertia *= 1e-3;
  m.finalize();
  PlantConfig<double, 3> c = quiet_config<double, 3>();
  c.hard_stop.enabled = true;
  PlantSimulation<double, 3> plant(m, c);
  plant.reset(VecN<double, 3>::Zero(), VecN<double, 3>(2, -2, 2));
  const double step = plant.stable_step_s(plant.q());
  EXPECT_LT(step, 1e-5);
  EXPECT_EQ(plant.step_ns(), hal::TimeNs(step * 1e9));
  const double e0 = plant.energy();
  double late = 0;  // the fastest joint rate over the last 50 ms
  for (int k = 0; k < 100; ++k) {
    plant.advance(kMs);
    if (k >= 50) late = std::max(late, plant.qd().cwiseAbs().maxCoeff());
  }
  EXPECT_TRUE(plant.q().allFinite() && plant.qd().allFinite());
  EXPECT_LT(plant.energy(), e0);
  EXPECT_LT(late, 1e-3);
}

// End stops: released with 8 rad/s into the roll limit (45 deg), the joint overshoots by less
// than 2 degrees and comes back inside; the model's motion stays finite.
TEST(PlantStops, HardStopHolds) {
  PlantConfig<double, 3> c = quiet_config<double, 3>();
  c.hard_stop.enabled = true;
  const Model<double, 3> m = gimbal_model();
  PlantSimulation<double, 3> plant(m, c);
  plant.reset(Vec3<double>(0, 0.7, 0), Vec3<double>(0, 8, 0));
  double qmax = 0;
  for (int k = 0; k < 500; ++k) {
    plant.advance(kMs);
    qmax = std::max(qmax, plant.q()(1));
    ASSERT_TRUE(plant.qd().allFinite());
  }
  EXPECT_GT(qmax, m.upper(1));
  EXPECT_LT(qmax, m.upper(1) + 2 * gimbal::test::kPi / 180);
}

// ---- faults ---------------------------------------------------------------------------------

TEST(PlantFaults, Schedule) {
  PlantConfig<double, 3> c = quiet_config<double, 3>();
  c.add_fault(FaultConfig{FaultKind::imu_stop, 0, 0.10, 0.15, 0});
  c.add_fault(FaultConfig{FaultKind::joint_stop, 1, 0.20, 0.25, 0});
  c.add_fault(FaultConfig{FaultKind::motor_error, 2, 0.30, 0.35, 0x2a});
  Model<double, 3> m = gimbal_model();
  m.gravity.setZero();
  PlantSimulation<double, 3> plant(m, c);
  plant.reset(Vec3<double>::Zero(), Vec3<double>::Zero());
  ASSERT_TRUE(plant.drives().enable());
  plant.drives().command_torque(Vec3<double>(0.001, 0.001, 0.001));
  hal::JointStates<double, 3> js;
  hal::ImuSample<double> s;
  hal::TimeNs frozen_stamp = -1;
  for (int k = 1; k <= 450; ++k) {
    const double t0 = plant.now_s();
    if (k == 320) {  // enabling during a motor error reports the refusal
      EXPECT_FALSE(plant.drives().enable());
    }
    plant.drives().command_torque(Vec3<double>(0.001, 0.002 + 1e-5 * k, 0.001));
    plant.advance(kMs);
    const double t = plant.now_s();
    const bool fresh = plant.imu().read(s);
    plant.drives().read(js);
    // IMU: no new sample for instants in [0.10, 0.15).
    EXPECT_EQ(fresh, !(t >= 0.10 - 1e-12 && t < 0.15 - 1e-12)) << t;
    // Joint 1: frozen state with a frozen timestamp for replies in [0.20, 0.25), valid stays true.
    if (t >= 0.20 - 1e-12 && t < 0.25 - 1e-12) {
      if (frozen_stamp < 0) frozen_stamp = js[1].timestamp_ns;
      EXPECT_EQ(js[1].timestamp_ns, frozen_stamp);
      EXPECT_LT(js[1].timestamp_ns, plant.now_ns());
      EXPECT_TRUE(js[1].valid);
      // Its commands are not received: it keeps the one from before the stop.
      EXPECT_NEAR(plant.command()(1), 0.002 + 1e-5 * 200, 1e-12);
    } else {
      EXPECT_EQ(js[1].timestamp_ns, plant.now_ns());
    }
    EXPECT_EQ(js[0].timestamp_ns, plant.now_ns());
    // Joint 2: DriveFault::other with the code and no torque during [0.30, 0.35).
    const bool err = t0 >= 0.30 - 1e-12 && t0 < 0.35 - 1e-12;
    if (t >= 0.30 - 1e-12 && t < 0.35 - 1e-12) {
      EXPECT_EQ(js[2].fault, hal::DriveFault::other) << t;
      EXPECT_EQ(js[2].fault_code, 0x2au);
    } else {
      EXPECT_EQ(js[2].fault, hal::DriveFault::none) << t;
    }
    if (err) {
      EXPECT_EQ(plant.motor_torque()(2), 0.0) << t;
    } else {
      EXPECT_EQ(plant.motor_torque()(2), 0.001) << t;
    }
    EXPECT_EQ(plant.motor_torque()(0), 0.001);
  }
  EXPECT_GE(frozen_stamp, 0);
}

// ---- through the HAL ------------------------------------------------------------------------

/// A joint PD controller that sees the plant only through the hal:: interfaces.
template <typename S> struct PdController {
  hal::Clock& clock;
  hal::JointDrives<S, 3>& drives;
  VecN<S, 3> target, kp, kd;
  hal::TimeNs last = -1;
  void tick() {
    hal::JointStates<S, 3> js;
    drives.read(js);
    VecN<S, 3> tau = VecN<S, 3>::Zero();
    for (int i = 0; i < 3; ++i) {
      const auto& j = js[std::size_t(i)];
      if (j.valid) tau(i) = kp(i) * (target(i) - j.position) - kd(i) * j.velocity;
    }
    drives.command_torque(tau);
    last = clock.now_ns();
  }
};

// The gimbal held against gravity on a level fixed base (real friction, 14-bit encoders,
// difference velocity, motor lag): after 3 s the joints rest near the target with
// kp (target - q) = g(q) to within the model's Coulomb friction and half a count of encoder
// error; disabled drives let it sag far away (negative control).
TYPED_TEST(PlantTest, PdThroughHalHoldsAgainstGravity) {
  using S = TypeParam;
  PlantConfig<S, 3> c;
  for (auto& mc : c.motor) mc.bandwidth_hz = S(300);
  const Model<S, 3> m = gimbal_model_as<S>();
  const VecN<S, 3> target(S(0.3), S(0.35), S(-0.5));
  const VecN<S, 3> kp(S(4), S(4), S(4)), kd(S(0.04), S(0.04), S(0.03));
  for (bool enable : {true, false}) {
    PlantSimulation<S, 3> plant(m, c);
    plant.reset(VecN<S, 3>::Zero(), VecN<S, 3>::Zero());
    PdController<S> pd{plant.clock(), plant.drives(), target, kp, kd};
    if (enable) {
      ASSERT_TRUE(pd.drives.enable());
    }
    for (int k = 0; k < 3000; ++k) {
      pd.tick();
      plant.advance(kMs);
    }
    EXPECT_EQ(pd.last, 2999 * kMs);
    const VecN<double, 3> q = plant.q().template cast<double>();
    const double err = (q - target.template cast<double>()).norm();
    if (!enable) {
      EXPECT_GT(err, 0.3);
      continue;
    }
    EXPECT_LT(err, 0.05);
    EXPECT_LT(plant.qd().norm(), S(0.05));
    Data<double, 3> d;
    const Model<double, 3> md = m.template cast<double>();
    const Vec3<double> g = gravity_torque(md, d, Mat3<double>::Identity(), q);
    EXPECT_GT(g.norm(), 0.01);  // gravity does act
    const Vec3<double> hold = (kp.template cast<double>().array() *
                               (target.template cast<double>() - q).array()).matrix();
    for (int i = 0; i < 3; ++i)
      EXPECT_NEAR(hold(i), g(i), double(m.coulomb(i)) + 4 * 2 * gimbal::test::kPi / 16384 + 1e-4) << i;
  }
}

// ---- freestanding build ---------------------------------------------------------------------

// The instantiation compiled with -fno-exceptions -fno-rtti EIGEN_NO_MALLOC runs every model
// without a single operator new (the run_plant object is static: constructed inside the window).
TEST(PlantFreestanding, RunsWithoutHeap) {
  const Model<float, 3> m = gimbal_model_as<float>();
  const long before = g_news.load();
  const int samples = freestanding::run_plant(m);
  const long after = g_news.load();
  EXPECT_EQ(after - before, 0);
  EXPECT_GT(samples, 150);  // 200 ticks minus the 10 ms IMU stop and the latency
  EXPECT_LT(samples, 195);
  // Positive control: the counter sees an allocation.
  std::vector<int>* v = new std::vector<int>(3);
  EXPECT_GT(g_news.load(), after);
  delete v;
}

}  // namespace
}  // namespace gimbal::sim
