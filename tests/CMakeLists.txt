# GoogleTest: the host's package; when cross-compiling (the aarch64 preset) there is no target
# build of it in Debian, so it is built here from the sources Debian's libgtest-dev ships in
# /usr/src/googletest (its documented use), and the tests run under CMAKE_CROSSCOMPILING_EMULATOR.
if(CMAKE_CROSSCOMPILING AND EXISTS /usr/src/googletest/CMakeLists.txt)
  set(BUILD_GMOCK OFF CACHE BOOL "" FORCE)
  set(INSTALL_GTEST OFF CACHE BOOL "" FORCE)
  add_subdirectory(/usr/src/googletest ${CMAKE_BINARY_DIR}/googletest EXCLUDE_FROM_ALL SYSTEM)  # defines GTest::gtest, GTest::gtest_main
else()
  find_package(GTest REQUIRED)
endif()
include(GoogleTest)

# gimbal_test(<name> SOURCES ... [LIBS ...] [LABELS ...]): one GoogleTest executable whose
# tests ctest discovers one by one.
function(gimbal_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE GTest::gtest_main gimbal_core gimbal_warnings ${T_LIBS})
  target_compile_definitions(${name} PRIVATE GIMBAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # Cross-built (aarch64 under qemu): the typed core suites run the product's size in both
  # scalars, not every N (the host's release build does; CI's time is tight).
  if(CMAKE_CROSSCOMPILING)
    target_compile_definitions(${name} PRIVATE GIMBAL_TEST_PRODUCT_SIZES=1)
  endif()
  # Test executables are optimised for build time (-O1: the typed suites instantiate every
  # algorithm for float and double and many N; at -O3 they dominated CI). The product code is
  # still built and run at -O3 by the benchmarks, the CLI and the SIL.
  if(NOT GIMBAL_SANITIZE)
    target_compile_options(${name} PRIVATE -O1)
  endif()
  # Eigen's own checks (index bounds, sizes, aliasing) stay on in every test executable, also
  # where the build type defines NDEBUG: the release tests are the bounds check of the numerics.
  # (GCC 12 reports Eigen's aliasing check on a fresh matrix as maybe-uninitialized: a false
  # positive of the checks themselves, so that warning is off in the tests.)
  target_compile_options(${name} PRIVATE -UNDEBUG $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 PROPERTIES LABELS "${T_LABELS}")
endfunction()

# Reference numerics of the core suites (Eigen's general inverse, eigen-solver, SVD), compiled
# once instead of in every suite; same flags as the test executables.
add_library(gimbal_test_numerics STATIC EXCLUDE_FROM_ALL support/reference_numerics.cpp)
target_link_libraries(gimbal_test_numerics PUBLIC Eigen3::Eigen PRIVATE gimbal_warnings)
if(NOT GIMBAL_SANITIZE)
  target_compile_options(gimbal_test_numerics PRIVATE -O1)
endif()

# The asan preset (GIMBAL_SANITIZE) builds again only the suites of code that takes outside
# input or owns buffers: model and scenario parsing, the CLI, the CAN codecs and buses, the SIL
# runner, the controller's supervisor. The fixed-size numerics (core, the laws, the plant) run
# in the release build, with Eigen's bounds checks on (above); sanitising them cost about half
# of CI for no input they take from outside.
if(CMAKE_CROSSCOMPILING)
  # aarch64 under qemu-aarch64: the firmware (core numerics, the loop) and the HAL (codecs,
  # buses, drives) with all their unit tests; the host tools, oracles and SIL are the host's.
  set(GIMBAL_TEST_DIRS core control protocols can drives)
elseif(GIMBAL_SANITIZE)
  # (the controller suite of tests/control ran here too until the aarch64 leg needed its
  # 100 s of CI; it runs in the release build with Eigen's checks on)
  set(GIMBAL_TEST_DIRS host cli protocols can drives config emulated sil)
else()
  set(GIMBAL_TEST_DIRS core control sim sil host oracles cli protocols can drives config emulated fuzz linux fullstack targets runtime)
endif()
foreach(dir ${GIMBAL_TEST_DIRS})
  if(GIMBAL_TESTS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
if(GIMBAL_BENCHMARKS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/benchmarks/CMakeLists.txt)
  add_subdirectory(benchmarks)
endif()
