// `gimbal dynamics`: rigid-body dynamics of a URDF chain, one JSON object per line in and
// out (docs/cli.md has the schema).
#pragma once

#include "command.hpp"

#include <iosfwd>
#include <string>

namespace CLI {
class App;
}

namespace gimbal::cli {

struct DynamicsOptions {
  std::string model;  ///< URDF file
  std::string tool;   ///< tool link; empty: the only leaf
};

/// Declares the `dynamics` subcommand on app; selecting it sets run.
void add_dynamics_command(CLI::App& app, CommandRun& run);

/// Serves JSON lines from in to out (errors to err). Exit status: 0 all lines good,
/// 1 at least one line failed, 2 the model could not be loaded.
int run_dynamics(const DynamicsOptions& options, std::istream& in, std::ostream& out, std::ostream& err);

}  // namespace gimbal::cli
