// `gimbal`: the host command-line tool. Each subcommand lives in its own file
// (dynamics_command.cpp, ...) and registers itself here.
#include "can_command.hpp"
#include "dynamics_command.hpp"
#include "emulate_command.hpp"
#include "json_fields.hpp"
#include "model_command.hpp"
#include "sim_command.hpp"

#include <CLI/CLI.hpp>

#include <exception>
#include <iostream>

#ifndef GIMBAL_VERSION
#error "GIMBAL_VERSION must be defined (PROJECT_VERSION, by sim/cli/CMakeLists.txt)"
#endif

int main(int argc, char** argv) {
  std::ios::sync_with_stdio(false);
  CLI::App app{"gimbal " GIMBAL_VERSION ": host tools of the gimbal controller firmware", "gimbal"};
  app.set_version_flag("--version", "gimbal " GIMBAL_VERSION);
  app.require_subcommand(1);
  app.footer("Run 'gimbal SUBCOMMAND --help' for a subcommand's input and output. Details: docs/cli.md");

  gimbal::cli::CommandRun run;
  gimbal::cli::add_dynamics_command(app, run);
  gimbal::cli::add_sim_command(app, run);
  gimbal::cli::add_can_command(app, run);
  gimbal::cli::add_emulate_command(app, run);
  gimbal::cli::add_model_command(app, run);

  CLI11_PARSE(app, argc, argv);
  try {
    return run ? run() : 0;
  } catch (const std::exception& e) {
    std::cerr << "gimbal: " << gimbal::cli::one_line(e.what()) << '\n';  // names from files may hold anything
    return 2;
  }
}
