# The CAN bus conformance suite (test_conformance.cpp, one set of TEST_Ps) against each backend:
# - test_can_conformance: the in-process loopback (hal/loopback_bus.hpp), label `can`;
# - test_can_conformance_vcan: SocketCanBus on vcan0, plus SocketCAN-only tests with
#   independent peers (cansend, python3-can), label `vcan`. They need vcan interfaces, which
#   this machine's kernel does not have: tests/vcan/run_in_uml.sh runs them in User-Mode Linux
#   (the `vcan_uml` test, label `vcan_harness`). Without vcan they fail, they never skip.
add_library(gimbal_can_conformance OBJECT test_conformance.cpp)
target_link_libraries(gimbal_can_conformance PRIVATE GTest::gtest gimbal_hal gimbal_warnings)
if(NOT GIMBAL_SANITIZE)
  target_compile_options(gimbal_can_conformance PRIVATE -O1)
endif()

gimbal_test(test_can_conformance SOURCES loopback_backend.cpp $<TARGET_OBJECTS:gimbal_can_conformance>
            LIBS gimbal_hal LABELS can)

# The SocketCAN half is one ctest test (one process): under UML every process start costs a
# fraction of a second, so per-test discovery would triple the harness time. gtest's own
# output (printed by the harness) lists every case; GTEST_FILTER selects some.
if(TARGET gimbal_socketcan AND NOT CMAKE_CROSSCOMPILING)  # cross builds: no vcan, no target libsocketcan
  add_executable(test_can_conformance_vcan socketcan_backend.cpp test_socketcan_vcan.cpp
                 $<TARGET_OBJECTS:gimbal_can_conformance>)
  target_link_libraries(test_can_conformance_vcan PRIVATE GTest::gtest_main gimbal_socketcan gimbal_warnings)
  target_compile_definitions(test_can_conformance_vcan PRIVATE GIMBAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  if(NOT GIMBAL_SANITIZE)
    target_compile_options(test_can_conformance_vcan PRIVATE -O1)
  endif()
  add_test(NAME can_conformance_vcan COMMAND test_can_conformance_vcan)
  set_tests_properties(can_conformance_vcan PROPERTIES LABELS vcan TIMEOUT 180)

  # The harness: boots User-Mode Linux (this kernel has no CAN) and runs the `vcan` tests
  # there; its status is theirs. Not under the sanitizers (ASan's shadow memory and UML's
  # address space do not mix). The plain ctest presets exclude the label `vcan` itself.
  if(NOT GIMBAL_SANITIZE)
    add_test(NAME vcan_uml COMMAND ${PROJECT_SOURCE_DIR}/tests/vcan/run_in_uml.sh ${CMAKE_BINARY_DIR})
    set_tests_properties(vcan_uml PROPERTIES LABELS vcan_harness RUN_SERIAL TRUE TIMEOUT 300)
  endif()
endif()

# The lockstep sync codec and Port (hal/lockstep.hpp) on the loopback.
gimbal_test(test_lockstep SOURCES lockstep_test.cpp LIBS gimbal_hal LABELS can)
