# Cortex-M targets (bare metal, arm-none-eabi): start-up code, linker script and semihosting
# console shared by the images, the model as generated constants, the checks every image
# passes, and the loop-only image whose size is the firmware's footprint.

# The model reaches the MCU as generated constants from the host tool `gimbal model header`
# (never parsed on the target). GIMBAL_HOST_GIMBAL names the host build's `gimbal` (the m4f
# preset points it at build/release/sim/cli/gimbal; `make targets` builds that first).
set(GIMBAL_HOST_GIMBAL "" CACHE FILEPATH "The host build's gimbal CLI (generates the model constants)")
if(NOT GIMBAL_HOST_GIMBAL OR NOT EXISTS "${GIMBAL_HOST_GIMBAL}")
  message(FATAL_ERROR "firmware/targets/cortex_m: GIMBAL_HOST_GIMBAL='${GIMBAL_HOST_GIMBAL}' is not the host's gimbal CLI. "
                      "Build it first (cmake --preset release && cmake --build --preset release --target gimbal) "
                      "and configure with -DGIMBAL_HOST_GIMBAL=<source>/build/release/sim/cli/gimbal, or run `make targets`.")
endif()
set(GIMBAL_GENERATED_DIR ${CMAKE_CURRENT_BINARY_DIR}/generated CACHE INTERNAL "")
set(GIMBAL_MODEL_URDF ${PROJECT_SOURCE_DIR}/sim/models/gimbal_yrp.urdf)
add_custom_command(OUTPUT ${GIMBAL_GENERATED_DIR}/model_gimbal_yrp.hpp
  COMMAND ${CMAKE_COMMAND} -E make_directory ${GIMBAL_GENERATED_DIR}
  COMMAND ${GIMBAL_HOST_GIMBAL} model header --urdf ${GIMBAL_MODEL_URDF} --name gimbal_yrp
          --output ${GIMBAL_GENERATED_DIR}/model_gimbal_yrp.hpp
  DEPENDS ${GIMBAL_MODEL_URDF} ${GIMBAL_HOST_GIMBAL}
  COMMENT "gimbal model header: sim/models/gimbal_yrp.urdf")
add_custom_target(gimbal_generated_model DEPENDS ${GIMBAL_GENERATED_DIR}/model_gimbal_yrp.hpp)

add_library(gimbal_cortex_m STATIC startup.cpp semihosting.cpp)
target_include_directories(gimbal_cortex_m PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${GIMBAL_GENERATED_DIR})
target_link_libraries(gimbal_cortex_m PRIVATE gimbal_core gimbal_warnings gimbal_freestanding)
add_dependencies(gimbal_cortex_m gimbal_generated_model)

# gimbal_image(TARGET STACK_BYTES [NO_DOUBLE]): link TARGET as a bare-metal image for QEMU
# mps2-an386 with a main stack of STACK_BYTES, then check it: no allocator reachable (malloc,
# free, new, delete, sbrk), no exception or RTTI machinery, and with NO_DOUBLE no
# double-precision arithmetic (no __aeabi_d* soft-float calls and no f2d/d2f conversions).
function(gimbal_image target stack)
  cmake_parse_arguments(I "NO_DOUBLE" "" "" ${ARGN})
  set_target_properties(${target} PROPERTIES SUFFIX ".elf")
  target_link_libraries(${target} PRIVATE gimbal_cortex_m)
  # -O3: Eigen's fixed-size code needs the inlining (the 3-axis tick costs 10,468 instructions at
  # -O2, 39,700 at -Os, 6,900 at -O3); -ffp-contract=fast: the FPv4's fused multiply-add (std=c++17
  # alone leaves every a * b + c as two roundings and two instructions); -fno-math-errno: sqrtf
  # is the VSQRT instruction, not a call that may set errno. --param=inline-unit-growth=38 (GCC's
  # default 40): at -O3 the inliner spends whatever a change saves on more inlining until the unit
  # has grown by this share, so the image's flash follows the parameter. 38 holds both budgets
  # with GCC 12.2 and a margin on each (64 KiB flash, 6,000 instructions per tick): 65,324 B and
  # 5,841 (session 19; 33: 64,764 B and 5,971, 36: 65,332 and 5,927, 40: 66,596 and 5,807).
  # docs/performance.md has the figures.
  target_compile_options(${target} PRIVATE -O3 -ffp-contract=fast -fno-math-errno --param=inline-unit-growth=38)
  target_link_options(${target} PRIVATE
    -T${PROJECT_SOURCE_DIR}/firmware/targets/cortex_m/mps2_an386.ld -Wl,--defsym=_stack_size=${stack}
    -nostartfiles --specs=nano.specs
    -Wl,-Map=$<TARGET_FILE_DIR:${target}>/${target}.map -Wl,--print-memory-usage)
  set_target_properties(${target} PROPERTIES LINK_DEPENDS ${PROJECT_SOURCE_DIR}/firmware/targets/cortex_m/mps2_an386.ld)
  add_custom_command(TARGET ${target} POST_BUILD
    COMMAND ${CMAKE_COMMAND} -DELF=$<TARGET_FILE:${target}> -DNM=${CMAKE_NM} -DOBJDUMP=${GIMBAL_OBJDUMP}
            -DNO_DOUBLE=${I_NO_DOUBLE} -P ${PROJECT_SOURCE_DIR}/firmware/targets/cortex_m/check_image.cmake
    COMMENT "check_image: ${target}"
    VERBATIM)
endfunction()

# The loop alone against stub peripherals: its size is the firmware's footprint (the plant is
# not in it), and its disassembly proves the float build free of double arithmetic.
add_executable(gimbal_loop_m4f loop_image.cpp)
target_link_libraries(gimbal_loop_m4f PRIVATE gimbal_control gimbal_warnings gimbal_freestanding)
target_compile_definitions(gimbal_loop_m4f PRIVATE EIGEN_NO_MALLOC EIGEN_NO_DEBUG)
target_compile_options(gimbal_loop_m4f PRIVATE -fstack-usage -fcallgraph-info=su)
gimbal_image(gimbal_loop_m4f 0x1000 NO_DOUBLE)
