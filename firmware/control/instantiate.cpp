// Compile check: the whole loop for float and double under the firmware flags, for N = 1, 2, 3
// and 7: every branch on N in firmware/control (N < 3, N = 3, N > 3) and the extremes (4 to 6
// cost CI compile time and reach no other code path; firmware/core's check uses the same N, and the
// host CLI compiles N = 1..7 with the host flags).
#include "loop.hpp"

namespace gimbal::control {
#define GIMBAL_INSTANTIATE_LOOP(S, N) \
  template class Controller<S, N>;    \
  template class ControlLoop<S, N>;
GIMBAL_INSTANTIATE_LOOP(float, 1)
GIMBAL_INSTANTIATE_LOOP(float, 2)
GIMBAL_INSTANTIATE_LOOP(float, 3)
GIMBAL_INSTANTIATE_LOOP(float, 7)
GIMBAL_INSTANTIATE_LOOP(double, 1)
GIMBAL_INSTANTIATE_LOOP(double, 2)
GIMBAL_INSTANTIATE_LOOP(double, 3)
GIMBAL_INSTANTIATE_LOOP(double, 7)
#undef GIMBAL_INSTANTIATE_LOOP
}  // namespace gimbal::control
