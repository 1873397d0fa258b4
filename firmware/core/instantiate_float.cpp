// Every core algorithm instantiated for float (the MCU scalar).
#define GIMBAL_SCALAR float
#include "core/instantiate.inc"
