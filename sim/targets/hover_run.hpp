// The hover run of the plant images: the float control loop (firmware/control) against the
// plant simulator (sim/plant), the shipped gimbal's model as generated constants. A hovering
// vehicle with rotor vibration: calibrate at rest, go active, hold lock, score the pointing
// error (the angle between the camera's true orientation and the desired one, the loop's world
// tied to the true world when scoring starts, as the SIL does). Freestanding: the QEMU image
// (mps2_an386/) and the host build of the same run (host/) call run_hover() with their own tick
// counter, so the two summaries compare directly (tests/targets, m4f_plant_image).
#pragma once

#include "control/loop.hpp"
#include "sim/plant/plant.hpp"

#include <cstdint>

namespace gimbal::sim::targets {

using S = float;
constexpr int kJoints = 3;
using HoverPlant = PlantSimulation<S, kJoints>;
using HoverController = control::Controller<S, kJoints>;

constexpr int kHoverTicks = 3600;      ///< 3.6 s at 1 kHz (active from about 2.1 s)
constexpr int kHoverSettleTicks = 500; ///< scoring starts 0.5 s after activation
constexpr int kHoverMinScored = 1000;
constexpr float kHoverBoundDeg = 1.0f; ///< the run's pass bound on the peak error (measured 0.50)

/// The plant: RK4 at 4 kHz (four steps per tick: the motors' 1 kHz torque lag
/// needs h <= 0.44 ms); vibration of 0.5 deg/s and 0.5 m/s^2 rms per axis ramped in over 2.0..2.5 s (after the gyro calibration at rest and the activation). The
/// gimbal starts at q = 0 and swings to its rest first; the calibration waits for stillness.
inline PlantConfig<S, kJoints> hover_plant_config() {
  constexpr float kDeg = 3.14159265f / 180.0f;
  PlantConfig<S, kJoints> pc;
  pc.rate_hz = 4000;
  pc.seed = 7;
  for (int a = 0; a < 3; ++a) {
    pc.base.vibration.angular_rms(a) = 0.5f * kDeg;
    pc.base.vibration.linear_rms(a) = 0.5f;
  }
  pc.base.vibration.start_s = 2.0f;
  pc.base.vibration.ramp_s = 0.5f;
  return pc;
}

inline control::ControllerConfig<S, kJoints> hover_controller_config() {
  control::ControllerConfig<S, kJoints> cc;
  cc.rate_hz = 1000;
  cc.estimator.calibration_s = 1.0f;
  return cc;
}

struct HoverSummary {
  int ticks = 0, active_from = -1, scored = 0;
  float rms_deg = 0, max_deg = 0;
  std::uint64_t count_min = 0, count_mean = 0, count_max = 0;  ///< the counter's units per tick
  const char* refused = nullptr;  ///< the controller's refusal of its configuration
  bool ok = false;
};

/// Runs the hover on plant (constructed from hover_plant_config() and reset at q = 0) and
/// controller. count() is read before and after every loop.step(); elapsed(a, b) turns two
/// readings into units (the image: SysTick counts; the host: 0).
template <typename Count, typename Elapsed>
HoverSummary run_hover(HoverPlant& plant, HoverController& controller, const Model<S, kJoints>& model, Count count,
                       Elapsed elapsed) {
  constexpr float kDeg = 3.14159265f / 180.0f;
  HoverSummary r;
  if (const char* err = controller.configure(hover_controller_config(), model)) {
    r.refused = err;
    return r;
  }
  control::ControlLoop<S, kJoints> loop(controller, plant.clock(), plant.imu(), plant.drives());
  controller.start();
  float err_sq = 0;
  std::uint64_t count_sum = 0, count_min = ~std::uint64_t(0), count_max = 0;
  Mat3<S> C = Mat3<S>::Identity();
  bool aligned = false;
  for (int k = 0; k < kHoverTicks; ++k) {
    const auto c0 = count();
    const control::Outputs<S, kJoints>& out = loop.step();
    const std::uint64_t units = elapsed(c0, count());
    if (r.active_from >= 0 && k >= r.active_from + kHoverSettleTicks) {
      count_min = units < count_min ? units : count_min;
      count_max = units > count_max ? units : count_max;
      count_sum += units;
    }
    const Mat3<S> Rt = plant.tool_pose_world().R;
    if (out.state == hal::Lifecycle::active) {
      if (r.active_from < 0) r.active_from = k;
      if (!aligned && k >= r.active_from + kHoverSettleTicks) {
        C = Rt * out.tool_estimate.transpose();
        aligned = true;
      }
    }
    if (aligned) {
      const float e = so3::log<S>(Mat3<S>(Rt.transpose() * C * out.desired)).norm() / kDeg;
      r.max_deg = e > r.max_deg ? e : r.max_deg;
      err_sq += e * e;
      ++r.scored;
    }
    plant.advance(1'000'000);
  }
  r.ticks = kHoverTicks;
  r.rms_deg = r.scored > 0 ? __builtin_sqrtf(err_sq / static_cast<float>(r.scored)) : 0.0f;
  const std::uint64_t n = r.scored > 0 ? std::uint64_t(r.scored) : 1u;
  r.count_min = r.scored > 0 ? count_min : 0;
  r.count_mean = count_sum / n;
  r.count_max = count_max;
  r.ok = aligned && r.scored >= kHoverMinScored && r.max_deg < kHoverBoundDeg;
  return r;
}

}  // namespace gimbal::sim::targets
