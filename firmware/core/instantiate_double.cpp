// Every core algorithm instantiated for double (the host scalar).
#define GIMBAL_SCALAR double
#include "core/instantiate.inc"
