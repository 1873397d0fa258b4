// What the control loop talks to. A backend (plant simulator, CAN drives, an MCU's
// peripherals) implements these; the loop never sees which one it has.
//
// Interfaces are abstract classes without RTTI and without virtual destructors (a
// protected non-virtual one), so no backend drags operator delete into an MCU image.
#pragma once

#include "types.hpp"

namespace gimbal::hal {

/// Monotonic clock.
class Clock {
 public:
  virtual TimeNs now_ns() const = 0;

 protected:
  ~Clock() = default;
};

/// Tool-frame IMU.
template <typename S> class ImuSource {
 public:
  /// Writes the newest sample into out. Returns true when it is new since the previous call
  /// (out.timestamp_ns tells its age), false when nothing new arrived (out untouched).
  virtual bool read(ImuSample<S>& out) = 0;

 protected:
  ~ImuSource() = default;
};

/// The N joint drives of the chain, joint 1 (nearest the base) first.
template <typename S, int N> class JointDrives {
 public:
  /// Writes the last state of every drive; a drive that never replied has valid = false.
  virtual void read(JointStates<S, N>& out) = 0;
  /// Torque commands [N m]; drives that are disabled ignore them.
  virtual void command_torque(const VecN<S, N>& torque) = 0;
  /// Energise the drives (torque follows commands). Returns false if a drive refused.
  virtual bool enable() = 0;
  /// De-energise the drives: no torque, motors free. Always succeeds locally.
  virtual void disable() = 0;

 protected:
  ~JointDrives() = default;
};

/// Where the autopilot's view of the vehicle arrives (MAVLink, DroneCAN), if anywhere.
template <typename S> class VehicleSource {
 public:
  /// Returns true and writes out when a state newer than the previous call arrived.
  virtual bool read(VehicleState<S>& out) = 0;

 protected:
  ~VehicleSource() = default;
};

}  // namespace gimbal::hal
