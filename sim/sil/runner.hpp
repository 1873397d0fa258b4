// The SIL runner: the control loop of firmware/control against the plant of sim/plant, through
// the hal:: interfaces, on a scenario; with the figures a gimbal builder judges a tune by.
#pragma once

#include "scenario.hpp"

#include "control/config.hpp"
#include "hal/can_config.hpp"

#include <functional>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

namespace gimbal::sil {

/// The full-stack path (`gimbal sim --can-config`): the loop talks to CanBackend (hal/drives)
/// on an in-process LoopbackNetwork, the plant is behind EmulatedGimbal (sim/emulated).
struct CanRunOptions {
  std::string file;                         ///< the gimbal.toml it came from (for the summary)
  hal::can::SystemConfig<double, 3> system; ///< drives, IMU, bus; system.control_rate_hz is the loop rate
  double reply_delay_us = 100;              ///< when in the tick the drives' replies leave (state then)
};

struct RunOptions {
  std::optional<std::string> rate_law;  ///< override the scenario's controller.rate_law
  bool use_float = false;               ///< run the loop (and plant) in float, as on the MCU
  std::ostream* log = nullptr;          ///< CSV log (PlotJuggler-ready), one row per control tick
  int log_every = 1;                    ///< ... or per this many ticks
  std::function<void(double)> progress; ///< called with the fraction done, about every 1%
  std::optional<CanRunOptions> can;     ///< run through the whole CAN stack (3-axis, double only)
};

/// RMS, 99th percentile and maximum of a series [deg].
struct Stats {
  double rms = 0, p99 = 0, max = 0;
};

struct Event {
  double t = 0;  ///< run time [s] (negative: during start-up)
  std::string state, reason;
};

struct Settling {
  double at = 0;
  std::string command;
  std::optional<double> time;  ///< from the command until the tool stays within tolerance of the goal [s]
};

/// What the CAN path adds to a result.
struct CanRunResult {
  std::string file;
  double control_hz = 0, imu_rate_hz = 0, reply_delay_us = 0;
  bool fd = false;
  std::uint64_t frames_to_devices = 0, frames_to_firmware = 0;
  std::uint32_t unrouted = 0, unclaimed = 0, device_rejected = 0, tx_refused = 0, timeouts = 0;
  /// The camera's true world orientation against the one it had when scoring started (lock
  /// mode: what `gimbal emulate` reports from the plant alone, without the firmware's R_d).
  Stats hold_error;
};

struct RunResult {
  std::string scenario, model, rate_law, scalar;
  int joints = 0;
  double duration = 0;
  std::optional<double> active_at;  ///< run time of the first activation [s]
  double wall_seconds = 0, realtime_factor = 0;
  double plant_step_hz = 0;  ///< the plant's RK4 step rate: plant_hz, or more where the model needs it
  std::size_t scored_ticks = 0, inactive_ticks = 0;
  Stats error;                  ///< pointing error: angle between desired and true tool orientation
  std::array<Stats, 3> axis{};  ///< its components about the tool's x (roll), y (pitch), z (yaw) axes
  Stats estimate_error;         ///< angle between estimated and true tool orientation
  Stats control_error;          ///< angle between desired and estimated orientation (what the loop itself sees)
  std::vector<double> torque_rms, torque_max;
  /// RMS of each joint's torque change from one tick to the next over the score: the command's
  /// jitter (sensor noise fed through the law: what a motor hums and heats with) [N m].
  std::vector<double> torque_step_rms;
  double saturated_fraction = 0;
  std::vector<Event> events;
  std::vector<Settling> settling;
  std::string final_state, final_reason;
  std::vector<std::string> expectation_failures;
  std::optional<CanRunResult> can;  ///< set by the CAN path only
};

/// Runs the scenario. Throws ScenarioError for a scenario that does not fit its model, and
/// gimbal::host::ModelError for a bad model file.
/// With options.can: 3-axis models only, the double loop only, at system.control_rate_hz.
RunResult run_scenario(const Scenario& scenario, const RunOptions& options = {});

/// The controller configuration of a scenario ([controller], [rates], [supervisor], ...) as the
/// runner builds it; rate_law overrides the scenario's. Instantiated for (double, 3).
template <typename S, int N> control::ControllerConfig<S, N> controller_config(const Scenario& scenario, const std::string& rate_law);
/// The statistics of a series [deg] (reorders v).
Stats stats_of(std::vector<double>& v);

}  // namespace gimbal::sil
