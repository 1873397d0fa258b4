// The SIL runner: the control loop of firmware/control against the plant of sim/plant, through
// the hal:: interfaces, on a scenario; with the figures a gimbal builder judges a tune by.
#pragma once

#include "scenario.hpp"

#include <functional>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

namespace gimbal::sil {

struct RunOptions {
  std::optional<std::string> rate_law;  ///< override the scenario's controller.rate_law
  bool use_float = false;               ///< run the loop (and plant) in float, as on the MCU
  std::ostream* log = nullptr;          ///< CSV log (PlotJuggler-ready), one row per control tick
  int log_every = 1;                    ///< ... or per this many ticks
  std::function<void(double)> progress; ///< called with the fraction done, about every 1%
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

struct RunResult {
  std::string scenario, model, rate_law, scalar;
  int joints = 0;
  double duration = 0;
  std::optional<double> active_at;  ///< run time of the first activation [s]
  double wall_seconds = 0, realtime_factor = 0;
  std::size_t scored_ticks = 0, inactive_ticks = 0;
  Stats error;                  ///< pointing error: angle between desired and true tool orientation
  std::array<Stats, 3> axis{};  ///< its components about the tool's x (roll), y (pitch), z (yaw) axes
  Stats estimate_error;         ///< angle between estimated and true tool orientation
  Stats control_error;          ///< angle between desired and estimated orientation (what the loop itself sees)
  std::vector<double> torque_rms, torque_max;
  double saturated_fraction = 0;
  std::vector<Event> events;
  std::vector<Settling> settling;
  std::string final_state, final_reason;
  std::vector<std::string> expectation_failures;
};

/// Runs the scenario. Throws ScenarioError for a scenario that does not fit its model, and
/// gimbal::host::ModelError for a bad model file.
RunResult run_scenario(const Scenario& scenario, const RunOptions& options = {});

}  // namespace gimbal::sil
