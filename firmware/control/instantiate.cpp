// Compile check: the whole loop for float and double, N = 1..7, under the firmware flags.
#include "loop.hpp"

namespace gimbal::control {
#define GIMBAL_INSTANTIATE_LOOP(S, N) \
  template class Controller<S, N>;    \
  template class ControlLoop<S, N>;
GIMBAL_INSTANTIATE_LOOP(float, 1)
GIMBAL_INSTANTIATE_LOOP(float, 2)
GIMBAL_INSTANTIATE_LOOP(float, 3)
GIMBAL_INSTANTIATE_LOOP(float, 4)
GIMBAL_INSTANTIATE_LOOP(float, 5)
GIMBAL_INSTANTIATE_LOOP(float, 6)
GIMBAL_INSTANTIATE_LOOP(float, 7)
GIMBAL_INSTANTIATE_LOOP(double, 1)
GIMBAL_INSTANTIATE_LOOP(double, 2)
GIMBAL_INSTANTIATE_LOOP(double, 3)
GIMBAL_INSTANTIATE_LOOP(double, 4)
GIMBAL_INSTANTIATE_LOOP(double, 5)
GIMBAL_INSTANTIATE_LOOP(double, 6)
GIMBAL_INSTANTIATE_LOOP(double, 7)
#undef GIMBAL_INSTANTIATE_LOOP
}  // namespace gimbal::control
