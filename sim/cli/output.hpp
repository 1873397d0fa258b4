// The end of a subcommand's output: a failed write to stdout (a full disk, /dev/full, a closed
// pipe) is reported, not lost.
#pragma once

#include <iosfwd>

namespace gimbal::cli {

/// Flushes out; if out has failed (now or at an earlier write), prints
/// "gimbal COMMAND: cannot write the output: REASON" on err and returns false.
bool output_written(std::ostream& out, std::ostream& err, const char* command);

}  // namespace gimbal::cli
