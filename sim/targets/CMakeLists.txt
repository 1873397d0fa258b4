# Images that run the float loop against the compiled-in plant (QEMU): the hover run of
# hover_run.hpp. Start-up, linker script, semihosting and the generated model come from
# firmware/targets/cortex_m. On the host: the same run (host/), the images' reference.
if(CMAKE_SYSTEM_PROCESSOR STREQUAL "arm")
  add_subdirectory(mps2_an386)
elseif(GIMBAL_HOST AND NOT GIMBAL_SANITIZE)  # the reference run: not an input parser, not sanitised
  add_subdirectory(host)
endif()
