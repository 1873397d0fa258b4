// How a subcommand of `gimbal` plugs into main.cpp: add_<name>_command(app, run) declares the
// subcommand and its options on app; when the command line selects it, its parse callback
// stores in run the function that does the work and returns the exit status.
#pragma once

#include <functional>

namespace gimbal::cli {

using CommandRun = std::function<int()>;

}  // namespace gimbal::cli
