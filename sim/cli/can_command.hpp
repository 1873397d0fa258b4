// `gimbal can decode`: decodes a candump log (`candump -l` format) with the protocol codecs of
// hal/protocols/ and prints one JSON object per decoded message (docs/cli.md).
#pragma once

#include "command.hpp"

#include <iosfwd>
#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace gimbal::cli {

struct CanDecodeOptions {
  std::string log;                ///< candump log file ("-": stdin)
  std::vector<std::string> mit;   ///< MIT motors: "ID[@MASTER]=MODEL"
  bool gm6020 = false;            ///< decode GM6020 IDs (0x1FE, 0x1FF, 0x2FE, 0x2FF, 0x205..0x20B)
  std::string odrive;             ///< ODrive nodes: "all" or "0,1,5"; empty: none
  double timeout_s = 2.0;         ///< DroneCAN transfer timeout
};

/// Declares `can` and its subcommands `decode` and `check` (can_check.hpp) on app; selecting one sets run.
void add_can_command(CLI::App& app, CommandRun& run);

/// Decodes the log read from in (named name in messages). Exit status: 0 every line was a
/// frame (decoded or not), 1 some lines were not frames, 2 a bad option, a read error or
/// a failed write to out.
int run_can_decode(const CanDecodeOptions& options, std::istream& in, const std::string& name, std::ostream& out,
                   std::ostream& err);

}  // namespace gimbal::cli
