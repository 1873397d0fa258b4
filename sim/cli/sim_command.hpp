// `gimbal sim`: run a SIL scenario and print its figures (docs/cli.md, docs/scenarios.md).
#pragma once

#include "command.hpp"

#include <iosfwd>
#include <string>

namespace CLI {
class App;
}

namespace gimbal::cli {

struct SimOptions {
  std::string scenario;
  bool json = false;
  std::string log;   ///< CSV output, empty: none
  std::string plot;  ///< PNG output, empty: none
  int log_every = 1;
  std::string rate_law;  ///< "", computed_torque, pid_only
  bool baseline = false; ///< shorthand for rate_law = pid_only
  bool compare = false;  ///< run the scenario with both laws and compare
  bool use_float = false;
  bool progress = true;  ///< on a terminal only
  std::string can_config;  ///< gimbal.toml: run through the whole CAN stack, empty: plain SIL
  double reply_us = 100;   ///< CAN path: the drives' reply delay [us]
  bool reply_us_given = false;  ///< set by the parser: --reply-us given (refused without can_config)
};

void add_sim_command(CLI::App& app, CommandRun& run);

/// Exit status: 0 ran and met the scenario's expectations, 1 ran and missed one, 2 the scenario
/// or its model is bad, 3 the log, plot or stdout could not be written.
int run_sim(const SimOptions& options, std::ostream& out, std::ostream& err);

}  // namespace gimbal::cli
