# The Cortex-M4F images (issue 5): built with the m4f preset (arm-none-eabi) from this build's
# gimbal CLI, checked at link (no allocator, exceptions, RTTI; the loop image free of double
# arithmetic), the loop image run in QEMU mps2-an386, the worst-case stack against the
# reservation, the loop image's flash and RAM against their budgets, the plant image's run
# against the host's. Registered only where the cross compiler and QEMU are installed
# (scripts/install-deps.sh installs them).
find_program(GIMBAL_ARM_GXX arm-none-eabi-g++)
find_program(GIMBAL_QEMU_ARM qemu-system-arm)
if(NOT GIMBAL_ARM_GXX OR NOT GIMBAL_QEMU_ARM OR NOT TARGET gimbal)
  message(STATUS "tests/targets: arm-none-eabi-g++ or qemu-system-arm missing: the Cortex-M4F tests are not registered")
  return()
endif()
set(run ${CMAKE_CURRENT_SOURCE_DIR}/run_m4f.sh)
add_test(NAME m4f_build COMMAND ${run} build ${PROJECT_SOURCE_DIR} $<TARGET_FILE:gimbal>)
add_test(NAME m4f_loop_image COMMAND ${run} loop ${PROJECT_SOURCE_DIR})
add_test(NAME m4f_stack COMMAND ${run} stack ${PROJECT_SOURCE_DIR})
add_test(NAME m4f_size COMMAND ${run} size ${PROJECT_SOURCE_DIR})
set_tests_properties(m4f_build PROPERTIES LABELS targets FIXTURES_SETUP m4f RUN_SERIAL TRUE TIMEOUT 900)
set_tests_properties(m4f_loop_image m4f_stack m4f_size PROPERTIES LABELS targets FIXTURES_REQUIRED m4f TIMEOUT 300)
if(TARGET gimbal_hover_host)
  # The plant image (the hover run against the compiled-in plant) against the host float build
  # of the same run (sim/targets/host).
  add_test(NAME m4f_plant_image COMMAND ${run} plant ${PROJECT_SOURCE_DIR} $<TARGET_FILE:gimbal_hover_host>)
  set_tests_properties(m4f_plant_image PROPERTIES LABELS targets FIXTURES_REQUIRED m4f TIMEOUT 300)
endif()
