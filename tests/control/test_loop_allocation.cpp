// The whole loop (HAL read, tick, HAL write) never touches the heap, for float and double,
// in every lifecycle state, over thousands of ticks. Positive controls prove the hooks see
// allocations.
#include "../support/alloc_hook.hpp"

#include "control/loop.hpp"
#include "control_support.hpp"

namespace {

using namespace gimbal;
using namespace gimbal::control;
using gimbal::test::kMs;

// Minimal HAL backends: a resting gimbal whose IMU stops for a while (fault and recovery).
struct FakeClock final : hal::Clock {
  hal::TimeNs t = 0;
  hal::TimeNs now_ns() const override { return t; }
};
template <typename S> struct FakeImu final : hal::ImuSource<S> {
  const FakeClock* clock = nullptr;
  bool alive = true;
  bool read(hal::ImuSample<S>& out) override {
    if (!alive) return false;
    out = test::resting_imu<S>(Mat3<double>::Identity(), clock->t);
    out.gyro.x() = S(0.001) * S(std::sin(double(clock->t) * 1e-8));  // something to track
    return true;
  }
};
template <typename S> struct FakeDrives final : hal::JointDrives<S, 3> {
  const FakeClock* clock = nullptr;
  VecN<S, 3> last = VecN<S, 3>::Zero();
  bool on = false;
  void read(hal::JointStates<S, 3>& out) override {
    out = test::resting_joints<S, 3>(VecN<double, 3>(0.1, -0.05, 0.2), clock->t);
  }
  void command_torque(const VecN<S, 3>& t) override { last = t; }
  bool enable() override { return on = true; }
  void disable() override { on = false; }
};

template <typename S> class LoopAllocationTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(LoopAllocationTest, Scalars, gimbal::test::ScalarNames);

struct Counts {
  unsigned long eigen, news, mallocs;
};
Counts now() { return {alloc_hook::eigen_failures.load(), alloc_hook::news.load(), alloc_hook::mallocs.load()}; }

TYPED_TEST(LoopAllocationTest, ThousandsOfTicksAllocateNothing) {
  using S = TypeParam;
  ControllerConfig<S, 3> cfg;
  cfg.estimator.calibration_s = S(0.05);
  cfg.supervisor.auto_recover = true;
  Controller<S, 3> ctl;
  ASSERT_EQ(ctl.configure(cfg, test::gimbal_model().template cast<S>()), nullptr);
  FakeClock clock;
  FakeImu<S> imu;
  FakeDrives<S> drives;
  imu.clock = &clock;
  drives.clock = &clock;
  ControlLoop<S, 3> loop(ctl, clock, imu, drives);
  ctl.start();
  Command<S> pan;
  pan.mode = Mode::rate;
  pan.pan_rate = S(0.5);
  std::size_t states[3] = {0, 0, 0};
  const Counts before = now();
  Eigen::internal::set_is_malloc_allowed(false);
  for (int k = 0; k < 6000; ++k) {
    clock.t += kMs;
    imu.alive = !(k > 2000 && k < 2100);  // an IMU outage: fault, then automatic recovery
    if (k == 3000) ctl.command(pan);
    const Outputs<S, 3>& out = loop.step();
    ++states[std::size_t(out.state)];
  }
  Eigen::internal::set_is_malloc_allowed(true);
  const Counts after = now();
  EXPECT_EQ(after.eigen, before.eigen);
  EXPECT_EQ(after.news, before.news);
#ifdef GIMBAL_TEST_MALLOC_HOOK
  EXPECT_EQ(after.mallocs, before.mallocs);
#endif
  // Every state was visited, so every branch of the tick ran inside the window.
  EXPECT_GT(states[std::size_t(hal::Lifecycle::inactive)], 0u);
  EXPECT_GT(states[std::size_t(hal::Lifecycle::active)], 1000u);
  EXPECT_GT(states[std::size_t(hal::Lifecycle::fault)], 0u);
  EXPECT_TRUE(drives.on);
}

TEST(LoopAllocationHooks, SeeAllocations) {
  const Counts before = now();
  alloc_hook::quiet = true;
  Eigen::internal::set_is_malloc_allowed(false);
  Eigen::MatrixXd m(3, 3);  // a dynamic Eigen matrix: Eigen's hook
  Eigen::internal::set_is_malloc_allowed(true);
  alloc_hook::quiet = false;
  auto* p = new std::vector<int>(10);
  delete p;
#ifdef GIMBAL_TEST_MALLOC_HOOK
  void* volatile raw = std::malloc(16);
  std::free(raw);
#endif
  const Counts after = now();
  EXPECT_GT(after.eigen, before.eigen);
  EXPECT_GT(after.news, before.news);
#ifdef GIMBAL_TEST_MALLOC_HOOK
  EXPECT_GT(after.mallocs, before.mallocs);
#endif
  (void)m;
}

}  // namespace
