# libFuzzer targets of the protocol codecs (hal/protocols/). Two roles in one file:
# - standalone (cmake -S tests/fuzz, as run.sh does, with clang): builds the fuzz targets
#   with -fsanitize=fuzzer,address,undefined;
# - inside the project (add_subdirectory from tests/): registers the ctest `fuzz_build` and
#   one short run per target (label `fuzz`), which call run.sh.
cmake_minimum_required(VERSION 3.22)

set(GIMBAL_FUZZ_TARGETS fuzz_mit fuzz_gm6020 fuzz_odrive fuzz_dronecan_messages fuzz_dronecan_receiver)

if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  project(gimbal_fuzz LANGUAGES CXX)
  set(CMAKE_CXX_STANDARD 17)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "the fuzz targets need clang (libFuzzer): configure with CMAKE_CXX_COMPILER=clang++")
  endif()
  get_filename_component(root ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)
  foreach(t ${GIMBAL_FUZZ_TARGETS})
    add_executable(${t} ${t}.cpp)
    target_include_directories(${t} PRIVATE ${root}/hal ${CMAKE_CURRENT_SOURCE_DIR})
    # The codecs under the firmware's discipline (no exceptions, no RTTI) and warnings.
    target_compile_options(${t} PRIVATE -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all
                           -fno-exceptions -fno-rtti -Wall -Wextra -Wconversion -Wsign-conversion -Werror)
    target_link_options(${t} PRIVATE -fsanitize=fuzzer,address,undefined)
  endforeach()
  return()
endif()

option(GIMBAL_FUZZ "Register the short libFuzzer runs of the codecs (needs clang++)" ON)
find_program(GIMBAL_FUZZ_CXX NAMES clang++-14 clang++)
if(NOT GIMBAL_FUZZ OR GIMBAL_SANITIZE)  # the asan preset already runs every test sanitized
  return()
endif()
if(NOT GIMBAL_FUZZ_CXX)
  message(STATUS "fuzz: no clang++ found, the fuzz tests are not registered")
  return()
endif()
set(GIMBAL_FUZZ_SECONDS 3 CACHE STRING "Seconds each fuzz target runs in ctest")
set(fuzz_build ${CMAKE_BINARY_DIR}/fuzz)
add_test(NAME fuzz_build COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run.sh --build-only ${fuzz_build})
set_tests_properties(fuzz_build PROPERTIES LABELS fuzz FIXTURES_SETUP fuzz_binaries TIMEOUT 240
                     ENVIRONMENT "CXX=${GIMBAL_FUZZ_CXX}")
foreach(t ${GIMBAL_FUZZ_TARGETS})
  add_test(NAME ${t} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run.sh --no-build ${fuzz_build} ${GIMBAL_FUZZ_SECONDS} ${t})
  set_tests_properties(${t} PROPERTIES LABELS fuzz FIXTURES_REQUIRED fuzz_binaries TIMEOUT 120)
endforeach()
