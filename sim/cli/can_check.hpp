// `gimbal can check gimbal.toml [--json]`: loads and validates a CAN system configuration
// (firmware/host/can_config.hpp, docs/configuration.md) and prints its summary, the bus-load
// breakdown and the warnings and errors.
#pragma once

#include "command.hpp"

#include <iosfwd>
#include <string>

namespace CLI {
class App;
}

namespace gimbal::cli {

struct CanCheckOptions {
  std::string file;   ///< gimbal.toml
  bool json = false;  ///< one JSON object on stdout instead of the text summary
};

/// Declares `check` on the `can` subcommand; selecting it sets run.
void add_can_check_command(CLI::App& can, CommandRun& run);

/// Exit status: 0 valid, no warnings; 1 valid with warnings; 2 errors (unreadable file, TOML
/// syntax, a bad key or value, an ID collision, a bus load above 100 %) or stdout failed.
int run_can_check(const CanCheckOptions& options, std::ostream& out, std::ostream& err);

}  // namespace gimbal::cli
