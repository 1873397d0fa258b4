// The loop-only Cortex-M4F image: the float 3-axis loop (firmware/control) against stub
// peripherals, the shipped gimbal's model as generated constants. What a board port replaces
// are the three stubs (docs/bring-up.md): a timer for the clock, the IMU driver, the CAN
// drives. Its size is the firmware's footprint; in QEMU (-icount shift=0) it reports the
// instructions of a tick from start-up (calibration) through active holding.
#include "model_gimbal_yrp.hpp"
#include "semihosting.hpp"

#include "control/loop.hpp"
#include "core/long_division.hpp"

#include <cstdint>

namespace {

using S = float;
constexpr int N = 3;
using gimbal::semihosting::Line;

volatile std::uint32_t& reg(std::uintptr_t a) { return *reinterpret_cast<volatile std::uint32_t*>(a); }
constexpr std::uintptr_t kSystCsr = 0xE000E010, kSystRvr = 0xE000E014, kSystCvr = 0xE000E018;
constexpr std::uint32_t kInstructionsPerCount = 40;  // QEMU mps2: SysTick at 25 MHz, -icount shift=0

class TickClock final : public gimbal::hal::Clock {
 public:
  gimbal::hal::TimeNs now_ns() const override { return now; }
  gimbal::hal::TimeNs now = 0;
};

// A gimbal at rest, level, with a slowly turning base: the IMU reads gravity and a small rate.
class StubImu final : public gimbal::hal::ImuSource<S> {
 public:
  explicit StubImu(const TickClock& c) : clock_(c) {}
  bool read(gimbal::hal::ImuSample<S>& out) override {
    out.gyro = gimbal::hal::Vec3<S>(0.001f, -0.002f, 0.0005f);
    out.accel = gimbal::hal::Vec3<S>(0.0f, 0.0f, 9.81f);
    out.timestamp_ns = clock_.now;
    out.valid = true;
    return true;
  }

 private:
  const TickClock& clock_;
};

class StubDrives final : public gimbal::hal::JointDrives<S, N> {
 public:
  explicit StubDrives(const TickClock& c) : clock_(c) {}
  void read(gimbal::hal::JointStates<S, N>& out) override {
    for (auto& j : out) {
      j.position = 0.0f;
      j.velocity = 0.0f;
      j.valid = true;
      j.timestamp_ns = clock_.now;
    }
  }
  void command_torque(const gimbal::hal::VecN<S, N>& t) override { last = t; }
  bool enable() override { return true; }
  void disable() override {}
  gimbal::hal::VecN<S, N> last = gimbal::hal::VecN<S, N>::Zero();

 private:
  const TickClock& clock_;
};

TickClock g_clock;
StubImu g_imu(g_clock);
StubDrives g_drives(g_clock);
gimbal::control::Controller<S, N> g_controller;

}  // namespace

[[gnu::cold]] int image_main() {
  const gimbal::Model<S, N> model = gimbal::generated::gimbal_yrp<S>();
  gimbal::control::ControllerConfig<S, N> cc;
  cc.estimator.calibration_s = 0.5f;
  if (const char* err = g_controller.configure(cc, model)) {
    Line().str("controller configuration refused: ").str(err).end();
    return 2;
  }
  gimbal::control::ControlLoop<S, N> loop(g_controller, g_clock, g_imu, g_drives);
  g_controller.start();

  reg(kSystRvr) = 0x00FFFFFF;
  reg(kSystCvr) = 0;
  reg(kSystCsr) = 5;
  while (reg(kSystCvr) == 0) {
  }
  constexpr int kTicks = 1500;  // 0.5 s calibration, then active
  std::uint32_t lo = 0xFFFFFFFFu, hi = 0;
  std::uint64_t sum = 0;
  int active = 0;
  for (int k = 0; k < kTicks; ++k) {
    g_clock.now += 1'000'000;
    const std::uint32_t t0 = reg(kSystCvr);
    const auto& out = loop.step();
    const std::uint32_t c = (t0 - reg(kSystCvr)) & 0x00FFFFFFu;
    if (out.state == gimbal::hal::Lifecycle::active) {
      ++active;
      lo = c < lo ? c : lo;
      hi = c > hi ? c : hi;
      sum += c;
    }
  }
  const bool finite = g_drives.last.allFinite();
  Line().str("loop image: ").i64(kTicks).str(" ticks, ").i64(active).str(" active, torque finite: ").str(finite ? "yes" : "no").end();
  std::uint64_t mean = sum * kInstructionsPerCount;
  if (active > 0) gimbal::long_divide(mean, static_cast<std::uint32_t>(active));  // 32-bit divisions only
  if (active > 0)
    Line()
        .str("instructions per active tick: min ")
        .u64(std::uint64_t(lo) * kInstructionsPerCount)
        .str(" mean ")
        .u64(mean)
        .str(" max ")
        .u64(std::uint64_t(hi) * kInstructionsPerCount)
        .end();
  return active > 0 && finite ? 0 : 1;
}
