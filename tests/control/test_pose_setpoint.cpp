// The pose law (eq 86, eq 97, correction 5) closed around ideal rate tracking, and the
// setpoint generator's modes and limits on SO(3).
#include "control/pose_law.hpp"
#include "../core/random_model.hpp"

#include <gtest/gtest.h>

namespace {

using namespace gimbal;
using namespace gimbal::control;
using gimbal::test::Rng;

template <typename S> class PoseSetpointTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(PoseSetpointTest, Scalars, gimbal::test::ScalarNames);

template <typename S> double angle_between(const Mat3<S>& a, const Mat3<S>& b) {
  return so3::log<double>(Mat3<double>(a.template cast<double>().transpose() * b.template cast<double>())).norm();
}

// With omega_t = omega_c exactly (the cascade's assumption), V = |e|^2 / 2 obeys
// V-dot = -K |e|^2 for either law (correction 5), so |e(t)| = |e0| exp(-K t) for any start
// with |e0| < pi, even while R_d turns.
TYPED_TEST(PoseSetpointTest, BothLawsDecayTheErrorExponentially) {
  using S = TypeParam;
  Rng rng(3);
  for (PoseLaw law : {PoseLaw::tool, PoseLaw::spatial}) {
    for (int trial = 0; trial < 10; ++trial) {
      const double K = 8.0, dt = 1e-4;
      PoseController<S> pc;
      pc.configure(law, S(K), S(1e6));
      Mat3<double> Rt = rng.rotation();
      Reference<S> ref;
      Mat3<double> Rd = so3::exp<double>(rng.rotation_vector(0.2, 2.8)) * Rt;
      const Vec3<double> wd = rng.vec3(-0.5, 0.5);  // spatial rate of R_d
      ref.rate = wd.cast<S>();
      const double e0 = so3::log<double>(Mat3<double>(Rt.transpose() * Rd)).norm();
      double worst = 0;
      for (int k = 1; k <= 5000; ++k) {
        ref.R = Rd.cast<S>();
        const PoseCommand<S> c = pc.compute(Rt.cast<S>(), ref);
        // Exact flow of constant rates over dt (both exps are exact rotations).
        Rt = Rt * so3::exp<double>(Vec3<double>(c.rate.template cast<double>() * dt));
        Rd = so3::exp<double>(Vec3<double>(wd * dt)) * Rd;
        const double e = so3::log<double>(Mat3<double>(Rt.transpose() * Rd)).norm();
        const double expect = e0 * std::exp(-K * k * dt);
        worst = std::max(worst, std::abs(e - expect) / e0);
      }
      // First-order splitting of the two flows: O(K dt) relative, plus float round-off.
      const double tol = std::is_same_v<S, float> ? 3e-3 : 1.5e-3;
      EXPECT_LT(worst, tol) << "law " << int(law) << " trial " << trial;
    }
  }
}

TYPED_TEST(PoseSetpointTest, LawsAgreeAtZeroErrorAndFeedTheDesiredRate) {
  using S = TypeParam;
  Rng rng(4);
  const Mat3<S> R = rng.rotation().cast<S>();
  Reference<S> ref;
  ref.R = R;
  ref.rate = rng.vec3(-1, 1).cast<S>();
  PoseController<S> a, b;
  a.configure(PoseLaw::tool, S(10), S(100));
  b.configure(PoseLaw::spatial, S(10), S(100));
  const Vec3<S> wa = a.compute(R, ref).rate, wb = b.compute(R, ref).rate;
  const Vec3<S> body = R.transpose() * ref.rate;
  EXPECT_LT((wa - body).norm(), S(1e-5));
  EXPECT_LT((wb - body).norm(), S(1e-5));
}

// At the cut locus (|e| = pi) log's axis is arbitrary and may flip from tick to tick; the law
// must pick a way and keep it: the error then falls monotonically, never NaN.
TYPED_TEST(PoseSetpointTest, AntipodalErrorConvergesWithoutChatter) {
  using S = TypeParam;
  for (PoseLaw law : {PoseLaw::tool, PoseLaw::spatial}) {
    PoseController<S> pc;
    pc.configure(law, S(5), S(3));
    Mat3<double> Rt = Mat3<double>::Identity();
    Reference<S> ref;
    ref.R = so3::exp<double>(Vec3<double>(3.14159265358979323846, 0, 0)).cast<S>();
    double prev = 10;
    for (int k = 0; k < 4000; ++k) {
      const PoseCommand<S> c = pc.compute(Rt.cast<S>(), ref);
      ASSERT_TRUE(c.rate.allFinite());
      Rt = Rt * so3::exp<double>(Vec3<double>(c.rate.template cast<double>() * 1e-3));
      const double e = angle_between<S>(Rt.cast<S>(), ref.R);
      EXPECT_LE(e, prev + 1e-4) << "tick " << k;
      prev = e;
    }
    EXPECT_LT(prev, 1e-3);
  }
}

template <typename S> SetpointConfig<S> setpoint_config() { return SetpointConfig<S>{}; }

TYPED_TEST(PoseSetpointTest, SlewRespectsRateAndAccelerationLimitsAndArrives) {
  using S = TypeParam;
  SetpointGenerator<S> sp;
  const SetpointConfig<S> cfg = setpoint_config<S>();
  sp.configure(cfg, S(1000));
  const Mat3<S> I = Mat3<S>::Identity();
  sp.reset(I, I);
  Command<S> c;
  c.mode = Mode::angle;
  const Mat3<S> goal = so3::exp<S>(Vec3<S>(S(0.3), S(-2.2), S(1.9)));  // 170 deg-ish
  c.quaternion_wxyz = so3::to_quaternion_wxyz<S>(goal);
  sp.command(c);
  Vec3<S> prev_rate = Vec3<S>::Zero();
  double max_rate = 0, max_acc = 0;
  int arrived = -1;
  for (int k = 0; k < 5000; ++k) {
    const Reference<S>& r = sp.step(I, Vec3<S>::Zero());
    ASSERT_TRUE(r.R.allFinite());
    max_rate = std::max(max_rate, double(r.rate.norm()));
    max_acc = std::max(max_acc, double((r.rate - prev_rate).norm()) * 1000.0);
    prev_rate = r.rate;
    if (arrived < 0 && angle_between<S>(r.R, goal) < 1e-3) arrived = k;
  }
  EXPECT_LE(max_rate, double(cfg.max_rate) * (1 + 1e-5));
  EXPECT_LE(max_acc, double(cfg.max_acceleration) * (1 + 1e-3));
  ASSERT_GT(arrived, 0);
  // A bang-bang profile needs at least theta/v + v/a seconds; the limiter may take longer, not much.
  const double theta = so3::log<double>(goal.template cast<double>()).norm();
  const double t_min = theta / double(cfg.max_rate) + double(cfg.max_rate) / double(cfg.max_acceleration);
  EXPECT_GE(arrived / 1000.0, t_min * 0.95);
  EXPECT_LE(arrived / 1000.0, t_min * 1.6);
  EXPECT_LT(angle_between<S>(sp.reference().R, goal), 1e-4);
}

// No Euler angles inside: looking straight down (optical axis x along -z world), a pan
// command turns the camera about the vertical and keeps it looking down.
TYPED_TEST(PoseSetpointTest, PansWhileLookingStraightDown) {
  using S = TypeParam;
  SetpointGenerator<S> sp;
  sp.configure(setpoint_config<S>(), S(1000));
  const Mat3<S> down = so3::exp<S>(Vec3<S>(S(0), S(1.5707963267948966), S(0)));  // x -> -z
  ASSERT_LT((down * Vec3<S>::UnitX() - Vec3<S>(S(0), S(0), S(-1))).norm(), S(1e-6));
  const Mat3<S> I = Mat3<S>::Identity();
  sp.reset(down, I);
  Command<S> c;
  c.mode = Mode::rate;
  c.pan_rate = S(1.0);
  sp.command(c);
  for (int k = 0; k < 2000; ++k) {
    const Reference<S>& r = sp.step(I, Vec3<S>::Zero());
    ASSERT_TRUE(r.R.allFinite());
    EXPECT_LT(double((r.R * Vec3<S>::UnitX() - Vec3<S>(S(0), S(0), S(-1))).norm()), 1e-4) << "tick " << k;
  }
  // The goal turns 2 s x 1 rad/s; the reference lags on the acceleration ramp, then catches up.
  const Vec3<S> y = sp.reference().R * Vec3<S>::UnitY();
  const double turned = std::atan2(-double(y.x()), double(y.y()));
  EXPECT_NEAR(turned, 2.0, 5e-3);
  EXPECT_NEAR(double(sp.reference().rate.z()), 1.0, 1e-4);
}

TYPED_TEST(PoseSetpointTest, FollowTracksVehicleHeadingOutsideTheDeadband) {
  using S = TypeParam;
  SetpointGenerator<S> sp;
  const SetpointConfig<S> cfg = setpoint_config<S>();
  sp.configure(cfg, S(1000));
  const Mat3<S> I = Mat3<S>::Identity();
  sp.reset(I, I);
  Command<S> c;
  c.mode = Mode::follow;
  sp.command(c);
  // A yaw inside the deadband: the camera stays.
  const Mat3<S> small = so3::exp<S>(Vec3<S>(S(0), S(0), S(0.5) * cfg.follow_deadband));
  for (int k = 0; k < 3000; ++k) sp.step(small, Vec3<S>::Zero());
  EXPECT_LT(angle_between<S>(sp.reference().R, I), 1e-6);
  // A 60 deg yaw: the camera follows to within the deadband, keeping its entry offset
  // (it was at 0 while the vehicle was at half the deadband).
  const double yaw = 1.0471975511965976;
  const Mat3<S> big = so3::exp<S>(Vec3<S>(S(0), S(0), S(yaw)));
  for (int k = 0; k < 8000; ++k) sp.step(big, Vec3<S>::Zero());
  const Vec3<S> x = sp.reference().R * Vec3<S>::UnitX();
  EXPECT_NEAR(std::atan2(double(x.y()), double(x.x())), yaw - 1.5 * double(cfg.follow_deadband), 2e-3);
  EXPECT_NEAR(double(x.z()), 0.0, 1e-5);  // heading only: no pitch
}

TYPED_TEST(PoseSetpointTest, FpvFollowsTheWholeVehicleAttitude) {
  using S = TypeParam;
  SetpointGenerator<S> sp;
  sp.configure(setpoint_config<S>(), S(1000));
  const Mat3<S> I = Mat3<S>::Identity();
  const Mat3<S> tool = so3::exp<S>(Vec3<S>(S(0), S(0.3), S(0)));
  sp.reset(tool, I);
  Command<S> c;
  c.mode = Mode::fpv;
  sp.command(c);
  sp.step(I, Vec3<S>::Zero());  // entry captures the camera's offset from the vehicle
  const Mat3<S> Rv = so3::exp<S>(Vec3<S>(S(0.3), S(-0.2), S(0.8)));
  for (int k = 0; k < 5000; ++k) sp.step(Rv, Vec3<S>::Zero());
  EXPECT_LT(angle_between<S>(sp.reference().R, Mat3<S>(Rv * tool)), 2e-4);
}

TYPED_TEST(PoseSetpointTest, RecenterReturnsHomeThenLocks) {
  using S = TypeParam;
  SetpointGenerator<S> sp;
  sp.configure(setpoint_config<S>(), S(1000));
  const Mat3<S> I = Mat3<S>::Identity();
  sp.reset(so3::exp<S>(Vec3<S>(S(0.4), S(0.5), S(-1.0))), I);
  Command<S> c;
  c.mode = Mode::recenter;
  c.after_recenter = Mode::lock;
  sp.command(c);
  const Mat3<S> home = so3::exp<S>(Vec3<S>(S(0), S(0), S(0.2)));
  sp.set_home(home);  // the vehicle level (I): the recenter's goal is the home pose itself
  bool saw_recenter = false;
  for (int k = 0; k < 5000; ++k) {
    sp.step(I, Vec3<S>::Zero());
    saw_recenter = saw_recenter || sp.mode() == Mode::recenter;
  }
  EXPECT_TRUE(saw_recenter);
  EXPECT_EQ(sp.mode(), Mode::lock);
  EXPECT_LT(angle_between<S>(sp.reference().R, home), 6e-3);
}

}  // namespace
