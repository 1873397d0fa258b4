#include "output.hpp"

#include <cerrno>
#include <cstring>
#include <ostream>

namespace gimbal::cli {

bool output_written(std::ostream& out, std::ostream& err, const char* command) {
  // errno still holds the reason of the write that failed: after it the stream writes nothing.
  if (out) {
    errno = 0;
    out.flush();
  }
  if (out) return true;
  const int reason = errno;
  err << "gimbal " << command << ": cannot write the output: " << (reason != 0 ? std::strerror(reason) : "write error")
      << '\n';
  err.flush();
  return false;
}

}  // namespace gimbal::cli
