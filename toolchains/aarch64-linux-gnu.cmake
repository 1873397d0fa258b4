# aarch64 Linux companion boards (Raspberry Pi 4/5, Jetson): Debian's cross compiler. Tests
# built with it run under qemu-aarch64 (CMAKE_CROSSCOMPILING_EMULATOR), so ctest works as on
# the host.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)

find_program(CMAKE_C_COMPILER aarch64-linux-gnu-gcc REQUIRED)
find_program(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++ REQUIRED)
find_program(GIMBAL_QEMU_AARCH64 qemu-aarch64)
if(GIMBAL_QEMU_AARCH64)
  set(CMAKE_CROSSCOMPILING_EMULATOR ${GIMBAL_QEMU_AARCH64} -L /usr/aarch64-linux-gnu)
endif()

set(CMAKE_FIND_ROOT_PATH /usr/aarch64-linux-gnu)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)  # Eigen and GoogleTest headers are arch-independent
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)
# pkg-config would find the host's .pc files (libsocketcan): look only where arm64 packages put theirs.
set(ENV{PKG_CONFIG_LIBDIR} /usr/lib/aarch64-linux-gnu/pkgconfig:/usr/share/pkgconfig)
set(ENV{PKG_CONFIG_PATH} "")
