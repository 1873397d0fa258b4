// `gimbal emulate`: the emulated CAN-wired gimbal of sim/emulated/ (MIT motors, GM6020, ODrive,
// DroneCAN IMU) on a bus, driven by a scenario's plant (docs/emulation.md, docs/cli.md).
#pragma once

#include "command.hpp"

#include <iosfwd>
#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace gimbal::cli {

struct EmulateOptions {
  std::string bus = "loopback";  ///< "loopback" (in-process, simulated time) or a SocketCAN interface (real time)
  std::string config;            ///< gimbal.toml: the devices; empty: the built-in configuration (--drivers, --fd)
  std::string scenario;          ///< the plant: model, base motion, sensors, motors, faults
  double duration = 0;           ///< plant seconds to run, (0, 3600]; without duration_given: the scenario's start-up + duration
  double step_ms = 0;            ///< emulation step [ms], [0.001, 1000]; without step_given: 0.125 on the loopback, 0.25 on SocketCAN
  double latency_us = 0;         ///< every frame the devices send reaches the bus this much later [us], [0, 1e6]
  std::vector<std::string> drivers{"mit", "mit", "mit"};  ///< per joint: mit, gm6020, odrive
  bool fd = false;               ///< CAN FD bus (RawIMU in one frame)
  std::string candump;           ///< write every frame on the bus as a candump -l log; empty: none
  bool json = false;             ///< print the summary as one JSON object
  /// SocketCAN only: step the plant in lockstep with `gimbal-fw --lockstep` (hal/lockstep.hpp)
  /// instead of the wall clock: one control period per sync the firmware answers.
  bool lockstep = false;
  double lockstep_timeout_s = 5;  ///< lockstep: give up after this long (wall) without an answer, (0, 3600] s
  double reply_us = 100;          ///< lockstep: when in the period the MIT replies leave (as `gimbal sim --reply-us`), [0, 1e5]
  bool drivers_given = false, fd_given = false;  ///< set by the parser: built-in configuration options used
  bool duration_given = false, step_given = false;  ///< set by the parser: --duration, --step-ms given
};

void add_emulate_command(CLI::App& app, CommandRun& run);

/// Exit status: 0 ran, 2 bad options, scenario, model or configuration, 3 the log or stdout could
/// not be written, 4 the SocketCAN interface could not be opened, 5 lockstep: the firmware stopped
/// answering before the end.
int run_emulate(const EmulateOptions& options, std::ostream& out, std::ostream& err);

}  // namespace gimbal::cli
