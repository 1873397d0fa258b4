// The control loop behind the HAL: read the IMU, the drives and the vehicle source, tick,
// apply the lifecycle to the drives, write the torques. The same code runs against the plant
// simulator, the CAN backends or an MCU's peripherals.
#pragma once

#include "controller.hpp"
#include "hal/interfaces.hpp"

namespace gimbal::control {

template <typename S, int N> class ControlLoop {
 public:
  ControlLoop(Controller<S, N>& controller, hal::Clock& clock, hal::ImuSource<S>& imu,
              hal::JointDrives<S, N>& drives, hal::VehicleSource<S>* vehicle = nullptr)
      : controller_(controller), clock_(clock), imu_(imu), drives_(drives), vehicle_(vehicle) {}

  /// One tick; call it at the configured rate.
  [[gnu::hot, gnu::noinline]] const Outputs<S, N>& step() {
    in_.now_ns = clock_.now_ns();
    in_.imu_new = imu_.read(in_.imu);
    drives_.read(in_.joints);
    in_.vehicle = nullptr;
    if (vehicle_ != nullptr) {
      vehicle_->read(vehicle_state_);
      if (vehicle_state_.valid) in_.vehicle = &vehicle_state_;
    }
    const Outputs<S, N>& out = controller_.tick(in_);
    if (out.drives_enabled && !enabled_) {
      enabled_ = drives_.enable();
      if (!enabled_) {
        controller_.report_enable_failure();
        drives_.disable();
      }
    } else if (!out.drives_enabled && enabled_) {
      drives_.disable();
      enabled_ = false;
    }
    drives_.command_torque(enabled_ && out.drives_enabled ? out.torque : VecN<S, N>::Zero());
    return out;
  }

  /// Zero torque and drives off (shutdown path).
  void shutdown() {
    drives_.command_torque(VecN<S, N>::Zero());
    drives_.disable();
    enabled_ = false;
    controller_.stop();
  }

  bool drives_enabled() const { return enabled_; }
  const Inputs<S, N>& inputs() const { return in_; }

 private:
  Controller<S, N>& controller_;
  hal::Clock& clock_;
  hal::ImuSource<S>& imu_;
  hal::JointDrives<S, N>& drives_;
  hal::VehicleSource<S>* vehicle_;
  Inputs<S, N> in_{};
  hal::VehicleState<S> vehicle_state_{};
  bool enabled_ = false;
};

}  // namespace gimbal::control
