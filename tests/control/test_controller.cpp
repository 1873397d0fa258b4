// The whole tick: lifecycle, every supervisor reason within 2 ticks with torque off, the way
// back to active, the hold action, and no input making a NaN torque.
#include "control_support.hpp"

#include <cfenv>

namespace {

using namespace gimbal;
using namespace gimbal::control;
using gimbal::test::kMs;

template <typename S> class ControllerTest : public ::testing::Test {};
template <typename S> constexpr double pick(double f, double d) { return std::is_same_v<S, float> ? f : d; }
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(ControllerTest, Scalars, gimbal::test::ScalarNames);

template <typename S> struct Rig {
  Controller<S, 3> ctl;
  Inputs<S, 3> in;
  std::int64_t t = 0;
  Mat3<double> R = Mat3<double>::Identity();  // the tool's true orientation (resting)
  VecN<double, 3> q = VecN<double, 3>::Zero();

  explicit Rig(ControllerConfig<S, 3> cfg = ControllerConfig<S, 3>{}) {
    cfg.estimator.calibration_s = S(0.1);
    cfg.bias_probe_angle = S(0);  // the rig's sensors rest: a start-up probe would never arrive
    const char* err = ctl.configure(cfg, test::gimbal_model().template cast<S>());
    EXPECT_EQ(err, nullptr) << err;
    ctl.start();
  }
  /// One tick 1 ms later with fresh, resting sensors (unless told otherwise).
  const Outputs<S, 3>& tick(bool imu = true, bool joints = true) {
    t += kMs;
    in.now_ns = t;
    if (imu) in.imu = test::resting_imu<S>(R, t);
    in.imu_new = imu;
    if (joints) in.joints = test::resting_joints<S, 3>(q, t);
    return ctl.tick(in);
  }
  void run_until_active() {
    for (int k = 0; k < 500 && ctl.state() != hal::Lifecycle::active; ++k) tick();
    ASSERT_EQ(ctl.state(), hal::Lifecycle::active);
  }
};

TYPED_TEST(ControllerTest, CalibratesThenGoesActiveAndHoldsAtRestWithGravityTorque) {
  using S = TypeParam;
  Rig<S> rig;
  const Outputs<S, 3>& first = rig.tick();
  EXPECT_EQ(first.state, hal::Lifecycle::inactive);
  EXPECT_FALSE(first.drives_enabled);
  EXPECT_EQ(first.torque.norm(), S(0));
  rig.run_until_active();
  for (int k = 0; k < 100; ++k) rig.tick();
  const Outputs<S, 3>& out = rig.tick();
  EXPECT_TRUE(out.drives_enabled);
  // At rest on target the computed torque is the gravity torque g(q) of the model.
  Data<double, 3> d;
  const VecN<double, 3> g = gravity_torque<double, 3>(test::gimbal_model(), d, Mat3<double>::Identity(), rig.q);
  EXPECT_LT((out.torque.template cast<double>() - g).norm(), 1e-3 * (1 + g.norm()) + 1e-5);
}

// A still joint's encoder rate is exactly 0 but for an occasional count: every count starts
// the base estimate's differentiators decaying toward zero again, through the subnormal range
// (in the closed-loop SIL the yaw joint did this all the time), where x86 arithmetic is about a
// hundred times slower (the tick 1.6x slower on average, docs/performance.md). flush_tiny zeroes
// the states first, so no tick raised the underflow flag (the bound leaves 0.5 % for another
// compiler's contractions); without it 99 % (float) and 76 % (double) of them did.
TYPED_TEST(ControllerTest, AStillJointLeavesNoSubnormalState) {
  using S = TypeParam;
  Rig<S> rig;
  rig.run_until_active();
  int underflows = 0;
  constexpr int kTicks = 20'000;
  for (int k = 0; k < kTicks; ++k) {
    rig.t += kMs;
    rig.in.now_ns = rig.t;
    rig.in.imu = test::resting_imu<S>(rig.R, rig.t);
    rig.in.imu_new = true;
    rig.in.joints = test::resting_joints<S, 3>(rig.q, rig.t);
    if (k % 5000 == 0) rig.in.joints[0].velocity = S(2e-3);  // one encoder count in a millisecond
    std::feclearexcept(FE_ALL_EXCEPT);
    rig.ctl.tick(rig.in);
    if (std::fetestexcept(FE_UNDERFLOW)) ++underflows;
  }
  EXPECT_EQ(rig.ctl.state(), hal::Lifecycle::active);
  std::printf("underflow ticks %d\n", underflows);
  EXPECT_LE(underflows, kTicks / 200) << underflows << " of " << kTicks << " ticks underflowed";
}

// Each condition, set on one tick, is seen within 2 ticks: fault, the reason named, torque
// zero and drives off.
// A drive's reply is up to a tick old when the tick reads it (over a bus: sent after the last
// command). The tick carries each joint's angle to its own instant at the joint's rate: a rig fed
// the state of 3 ms ago, stamped so, commands what a rig fed the present state does; a state
// stamped in the future is taken as it is. Positive control: the old state stamped as present.
TYPED_TEST(ControllerTest, JointStatesAreCarriedToTheTicksInstant) {
  using S = TypeParam;
  const std::int64_t age = 3 * kMs;
  const VecN<double, 3> rate(1.5, -0.4, 0.7);  // rad/s, every joint turning
  Rig<S> late, now, future, stale;
  for (Rig<S>* r : {&late, &now, &future, &stale}) r->run_until_active();
  const double t_start = double(now.t) * 1e-9;
  auto states = [&](double t_of, std::int64_t stamp) {
    hal::JointStates<S, 3> j = test::resting_joints<S, 3>(VecN<double, 3>(rate * (t_of - t_start)), stamp);
    for (int i = 0; i < 3; ++i) j[std::size_t(i)].velocity = S(rate(i));
    return j;
  };
  double worst = 0, worst_future = 0, worst_stale = 0;
  for (int k = 0; k < 100; ++k) {
    Rig<S>* rigs[] = {&late, &now, &future, &stale};
    for (Rig<S>* r : rigs) {
      r->t += kMs;
      r->in.now_ns = r->t;
      r->in.imu = test::resting_imu<S>(r->R, r->t);
      r->in.imu_new = true;
    }
    const double t = double(now.t) * 1e-9;
    late.in.joints = states(t - 3e-3, now.t - age);
    now.in.joints = states(t, now.t);
    future.in.joints = states(t, now.t + kMs);
    stale.in.joints = states(t - 3e-3, now.t);
    const VecN<double, 3> want = now.ctl.tick(now.in).torque.template cast<double>();
    worst = std::max(worst, (late.ctl.tick(late.in).torque.template cast<double>() - want).norm());
    worst_future = std::max(worst_future, (future.ctl.tick(future.in).torque.template cast<double>() - want).norm());
    worst_stale = std::max(worst_stale, (stale.ctl.tick(stale.in).torque.template cast<double>() - want).norm());
    ASSERT_EQ(late.ctl.state(), hal::Lifecycle::active);
  }
  EXPECT_LT(worst, pick<S>(1e-7, 1e-12));  // measured 9e-9 N m (float), below 1e-15 (double)
  EXPECT_EQ(worst_future, 0.0);
  EXPECT_GT(worst_stale, 1e-5);  // positive control: measured 7.6e-5 N m (the gravity torque of 4.5 mrad)
}

template <typename S> void expect_fault_within_two_ticks(Rig<S>& rig, FaultReason want,
                                                         const std::function<void(Inputs<S, 3>&)>& spoil,
                                                         bool imu = true) {
  for (int k = 1; k <= 2; ++k) {
    rig.t += kMs;
    rig.in.now_ns = rig.t;
    if (imu) rig.in.imu = test::resting_imu<S>(rig.R, rig.t);
    rig.in.imu_new = imu;
    rig.in.joints = test::resting_joints<S, 3>(rig.q, rig.t);
    spoil(rig.in);
    const Outputs<S, 3>& out = rig.ctl.tick(rig.in);
    if (out.state == hal::Lifecycle::fault) {
      EXPECT_EQ(out.reason, want) << to_string(out.reason) << " instead of " << to_string(want);
      EXPECT_FALSE(out.drives_enabled);
      EXPECT_EQ(out.torque.norm(), S(0));
      return;
    }
  }
  ADD_FAILURE() << "no fault within 2 ticks for " << to_string(want);
}

TYPED_TEST(ControllerTest, EveryFaultIsCaughtWithinTwoTicksAndNamed) {
  using S = TypeParam;
  const S nan = std::numeric_limits<S>::quiet_NaN(), inf = std::numeric_limits<S>::infinity();
  struct Case {
    FaultReason reason;
    std::function<void(Inputs<S, 3>&)> spoil;
  };
  const std::vector<Case> cases = {
      {FaultReason::non_finite_input, [=](Inputs<S, 3>& in) { in.imu.gyro.y() = nan; }},
      {FaultReason::non_finite_input, [=](Inputs<S, 3>& in) { in.imu.accel.x() = inf; }},
      {FaultReason::non_finite_input, [=](Inputs<S, 3>& in) { in.joints[1].position = nan; }},
      {FaultReason::non_finite_input, [=](Inputs<S, 3>& in) { in.joints[2].velocity = -inf; }},
      {FaultReason::motor_fault, [](Inputs<S, 3>& in) { in.joints[0].fault = hal::DriveFault::over_current; }},
      {FaultReason::over_temperature, [](Inputs<S, 3>& in) { in.joints[2].temperature = S(120); }},
      {FaultReason::joint_limit, [](Inputs<S, 3>& in) { in.joints[1].position = S(1.2); }},  // roll limit 45 deg
      {FaultReason::joint_timeout, [](Inputs<S, 3>& in) { in.joints[0].timestamp_ns -= 50 * kMs; }},
      {FaultReason::joint_timeout, [](Inputs<S, 3>& in) { in.joints[2].valid = false; }},
      {FaultReason::runaway, [](Inputs<S, 3>& in) { in.joints[0].velocity = S(1e4); }},
  };
  for (const Case& c : cases) {
    Rig<S> rig;
    rig.run_until_active();
    expect_fault_within_two_ticks<S>(rig, c.reason, c.spoil);
  }
}

TYPED_TEST(ControllerTest, ImuTimeoutAndStaleTimestamps) {
  using S = TypeParam;
  {
    Rig<S> rig;
    rig.run_until_active();
    // The IMU stops: fault no later than 2 ticks after the timeout (5 ms) has elapsed.
    int ticks = 0;
    while (rig.tick(false).state == hal::Lifecycle::active && ticks < 100) ++ticks;
    EXPECT_EQ(rig.ctl.reason(), FaultReason::imu_timeout);
    EXPECT_GE(ticks, 4);
    EXPECT_LE(ticks, 6);
  }
  {
    Rig<S> rig;
    rig.run_until_active();
    // Samples keep coming but with a frozen timestamp: they must not keep the watchdog alive.
    const std::int64_t frozen = rig.t;
    int ticks = 0;
    for (; ticks < 100; ++ticks) {
      rig.t += kMs;
      rig.in.now_ns = rig.t;
      rig.in.imu = test::resting_imu<S>(rig.R, frozen);
      rig.in.imu_new = true;
      rig.in.joints = test::resting_joints<S, 3>(rig.q, rig.t);
      if (rig.ctl.tick(rig.in).state != hal::Lifecycle::active) break;
    }
    EXPECT_EQ(rig.ctl.reason(), FaultReason::imu_timeout);
    EXPECT_LE(ticks, 7);
  }
}

TYPED_TEST(ControllerTest, RunawayTrackingError) {
  using S = TypeParam;
  Rig<S> rig;
  rig.run_until_active();
  // The gyro claims a steady 1 rad/s roll the torque never corrects (a broken drive train).
  int ticks = 0;
  for (; ticks < 2000; ++ticks) {
    rig.t += kMs;
    rig.in.now_ns = rig.t;
    rig.in.imu = test::resting_imu<S>(rig.R, rig.t);
    rig.in.imu.gyro = Vec3<S>(S(1), S(0), S(0));
    rig.in.imu_new = true;
    rig.in.joints = test::resting_joints<S, 3>(rig.q, rig.t);
    if (rig.ctl.tick(rig.in).state != hal::Lifecycle::active) break;
  }
  EXPECT_EQ(rig.ctl.reason(), FaultReason::runaway);
  // 0.35 rad at 1 rad/s (the accelerometer is gated out while turning) plus the 300 ms window.
  EXPECT_NEAR(ticks, 650, 40);
}

TYPED_TEST(ControllerTest, RecoversOnlyAfterTheCauseIsGoneForTheRecoveryTime) {
  using S = TypeParam;
  Rig<S> rig;
  rig.run_until_active();
  expect_fault_within_two_ticks<S>(rig, FaultReason::motor_fault,
                                   [](Inputs<S, 3>& in) { in.joints[1].fault = hal::DriveFault::encoder; });
  // Cause still present: clear_fault does nothing.
  rig.ctl.clear_fault();
  for (int k = 0; k < 1000; ++k) {
    rig.t += kMs;
    rig.in.now_ns = rig.t;
    rig.in.imu = test::resting_imu<S>(rig.R, rig.t);
    rig.in.imu_new = true;
    rig.in.joints = test::resting_joints<S, 3>(rig.q, rig.t);
    rig.in.joints[1].fault = hal::DriveFault::encoder;
    rig.ctl.tick(rig.in);
  }
  EXPECT_EQ(rig.ctl.state(), hal::Lifecycle::fault);
  // Cause gone, no request yet: stays in fault (auto_recover is off by default).
  for (int k = 0; k < 1000; ++k) rig.tick();
  EXPECT_EQ(rig.ctl.state(), hal::Lifecycle::fault);
  EXPECT_EQ(rig.ctl.reason(), FaultReason::motor_fault);  // the reason is held
  rig.ctl.clear_fault();
  EXPECT_EQ(rig.tick().state, hal::Lifecycle::active);  // clear for > 500 ms already
  // auto_recover: back by itself after the recovery time, not before.
  ControllerConfig<S, 3> cfg;
  cfg.supervisor.auto_recover = true;
  Rig<S> a(cfg);
  a.run_until_active();
  expect_fault_within_two_ticks<S>(a, FaultReason::over_temperature,
                                   [](Inputs<S, 3>& in) { in.joints[0].temperature = S(100); });
  int ticks = 0;
  while (a.tick().state != hal::Lifecycle::active && ticks < 2000) ++ticks;
  EXPECT_NEAR(ticks, 500, 3);
}

TYPED_TEST(ControllerTest, HoldActionKeepsTheJointsOnImuLoss) {
  using S = TypeParam;
  ControllerConfig<S, 3> cfg;
  cfg.supervisor.action = FaultAction::hold;
  Rig<S> rig(cfg);
  rig.run_until_active();
  for (int k = 0; k < 20; ++k) rig.tick(false);
  const Outputs<S, 3>& out = rig.tick(false);
  EXPECT_EQ(out.state, hal::Lifecycle::fault);
  EXPECT_EQ(out.reason, FaultReason::imu_timeout);
  EXPECT_TRUE(out.drives_enabled);  // holding
  EXPECT_TRUE(out.torque.allFinite());
  // Holding on the spot against gravity: torque = g(q).
  Data<double, 3> d;
  const VecN<double, 3> g = gravity_torque<double, 3>(test::gimbal_model(), d, Mat3<double>::Identity(), rig.q);
  EXPECT_LT((out.torque.template cast<double>() - g).norm(), 1e-3 * (1 + g.norm()) + 1e-5);
  // A motor fault while holding: torque off.
  expect_fault_within_two_ticks<S>(rig, FaultReason::imu_timeout,
                                   [](Inputs<S, 3>& in) { in.joints[0].fault = hal::DriveFault::other; }, false);
}

TYPED_TEST(ControllerTest, RejectsNonFiniteCommands) {
  using S = TypeParam;
  Rig<S> rig;
  rig.run_until_active();
  Command<S> c;
  c.mode = Mode::rate;
  c.pan_rate = std::numeric_limits<S>::quiet_NaN();
  EXPECT_FALSE(rig.ctl.command(c));
  c.pan_rate = S(0);
  c.quaternion_wxyz.setZero();
  EXPECT_FALSE(rig.ctl.command(c));
  EXPECT_EQ(rig.tick().rejected_commands, 2u);
  EXPECT_EQ(rig.tick().mode, Mode::lock);
}

// The start mode is the controller's: entered after the start's recenter (the runtime used to
// send it as a command, which would have ended the bias probe), or at once without a recenter.
TYPED_TEST(ControllerTest, EntersTheStartModeAfterTheRecenter) {
  using S = TypeParam;
  for (const bool recenter : {true, false}) {
    ControllerConfig<S, 3> cfg;
    cfg.start_mode = Mode::follow;
    cfg.recenter_on_start = recenter;
    Rig<S> rig(cfg);
    rig.run_until_active();
    Mode m = rig.tick().mode;
    for (int k = 0; k < 200 && m != Mode::follow; ++k) m = rig.tick().mode;  // the rig rests at the zero pose
    EXPECT_EQ(m, Mode::follow) << "recenter " << recenter;
  }
}

// Thousands of ticks of hostile inputs: NaN, inf, huge, stale and future timestamps, invalid
// flags, faults, random commands. The torque is always finite and within the limits.
TYPED_TEST(ControllerTest, NoInputMakesANanTorque) {
  using S = TypeParam;
  gimbal::test::Rng rng(99);
  ControllerConfig<S, 3> cfg;
  cfg.supervisor.auto_recover = true;
  cfg.supervisor.recovery_ns = 2 * kMs;
  cfg.supervisor.action = FaultAction::hold;
  cfg.estimator.imu_latency_ns = 2 * kMs;  // the latency compensation's prediction on every tick
  Rig<S> rig(cfg);
  const S specials[] = {std::numeric_limits<S>::quiet_NaN(), std::numeric_limits<S>::infinity(),
                        -std::numeric_limits<S>::infinity(), S(1e30), S(-1e30), S(1e-30),
                        std::numeric_limits<S>::max(), std::numeric_limits<S>::denorm_min(), S(0)};
  auto value = [&](double typical) {
    const double u = rng.uniform();
    if (u < 0.03) return specials[std::size_t(rng.uniform(0, 8.999))];
    return S(rng.uniform(-typical, typical));
  };
  std::size_t active = 0, faults = 0;
  const VecN<S, 3> lim = test::gimbal_model().template cast<S>().effort_limit.cwiseMin(cfg.torque_limit);
  for (int k = 0; k < 20000; ++k) {
    rig.t += kMs;
    rig.in.now_ns = rig.t;
    const bool calm = (k / 2000) % 2 == 0;  // alternate calm and hostile stretches
    rig.in.imu = test::resting_imu<S>(rig.R, rig.t);
    rig.in.imu_new = rng.uniform() < 0.95;
    if (!calm) {
      for (int i = 0; i < 3; ++i) {
        rig.in.imu.gyro(i) += value(2.0);
        rig.in.imu.accel(i) += value(20.0);
      }
      const double u = rng.uniform();
      if (u < 0.05) rig.in.imu.timestamp_ns = rig.t - 1'000'000'000;
      else if (u < 0.1) rig.in.imu.timestamp_ns = rig.t + 1'000'000'000;
      else if (u < 0.12) rig.in.imu.timestamp_ns = std::numeric_limits<std::int64_t>::min();
      rig.in.imu.valid = rng.uniform() < 0.97;
    }
    rig.in.joints = test::resting_joints<S, 3>(rig.q, rig.t);
    if (!calm) {
      for (auto& j : rig.in.joints) {
        j.position = value(1.0);
        j.velocity = value(5.0);
        j.torque = value(2.0);
        j.temperature = S(40) + value(10.0);
        if (rng.uniform() < 0.01) j.fault = hal::DriveFault::other;
        if (rng.uniform() < 0.01) j.valid = false;
        if (rng.uniform() < 0.01) j.timestamp_ns = rig.t - 100 * kMs;
      }
    }
    if (rng.uniform() < 0.01) {
      Command<S> c;
      c.mode = Mode(std::uint8_t(rng.uniform(0, 5.999)));
      c.pan_rate = value(5.0);
      c.tilt_rate = value(5.0);
      c.roll_rate = value(5.0);
      for (int i = 0; i < 4; ++i) c.quaternion_wxyz(i) = value(1.0);
      c.frame = rng.uniform() < 0.5 ? AngleFrame::world : AngleFrame::vehicle;
      c.follow_pitch = rng.uniform() < 0.5;
      rig.ctl.command(c);
    }
    const Outputs<S, 3>& out = rig.ctl.tick(rig.in);
    ASSERT_TRUE(out.torque.allFinite()) << "tick " << k;
    for (int i = 0; i < 3; ++i) ASSERT_LE(std::abs(out.torque(i)), lim(i)) << "tick " << k;
    active += out.state == hal::Lifecycle::active;
    faults += out.state == hal::Lifecycle::fault;
  }
  // The run visited both states (so the test exercised the active law, not only fault).
  EXPECT_GT(active, 5000u);
  EXPECT_GT(faults, 100u);
}

TYPED_TEST(ControllerTest, ConfigurationErrorsNameTheField) {
  using S = TypeParam;
  Controller<S, 3> ctl;
  ControllerConfig<S, 3> cfg;
  cfg.tuning.rate_natural_frequency_hz = S(400);
  const char* err = ctl.configure(cfg, test::gimbal_model().template cast<S>());
  ASSERT_NE(err, nullptr);
  EXPECT_NE(std::string(err).find("tuning.rate_natural_frequency_hz"), std::string::npos) << err;
  cfg = ControllerConfig<S, 3>{};
  cfg.torque_limit(1) = std::numeric_limits<S>::quiet_NaN();
  err = ctl.configure(cfg, test::gimbal_model().template cast<S>());
  ASSERT_NE(err, nullptr);
  EXPECT_NE(std::string(err).find("torque_limit"), std::string::npos) << err;
  cfg = ControllerConfig<S, 3>{};
  cfg.estimator.imu_latency_ns = -1;
  err = ctl.configure(cfg, test::gimbal_model().template cast<S>());
  ASSERT_NE(err, nullptr);
  EXPECT_NE(std::string(err).find("estimator.imu_latency"), std::string::npos) << err;
  // The latency compensation's record (29 ticks to spare: 3.6 ms at 8 kHz) must reach a sample's age.
  cfg = ControllerConfig<S, 3>{};
  cfg.rate_hz = S(8000);
  cfg.estimator.imu_latency_ns = 3'700'000;
  err = ctl.configure(cfg, test::gimbal_model().template cast<S>());
  ASSERT_NE(err, nullptr);
  EXPECT_NE(std::string(err).find("estimator.imu_latency"), std::string::npos) << err;
  cfg.estimator.imu_latency_ns = 3'500'000;
  EXPECT_EQ(ctl.configure(cfg, test::gimbal_model().template cast<S>()), nullptr);
  cfg.estimator.imu_latency_ns = 3'700'000;
  cfg.estimator.latency_compensation = false;
  EXPECT_EQ(ctl.configure(cfg, test::gimbal_model().template cast<S>()), nullptr);
  // Unconfigured, it never drives.
  cfg.torque_limit(1) = std::numeric_limits<S>::quiet_NaN();
  ASSERT_NE(ctl.configure(cfg, test::gimbal_model().template cast<S>()), nullptr);
  Inputs<S, 3> in;
  ctl.start();
  EXPECT_FALSE(ctl.tick(in).drives_enabled);
}

}  // namespace
