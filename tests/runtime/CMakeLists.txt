# The Linux runtime (firmware/targets/linux: gimbal_runtime, gimbal-fw).
# - test_runtime (label `runtime`): the tick in-process on the loopback network against a peer
#   playing the IMU and three MIT motors; the configuration tables; no heap in the tick.
# - runtime_vcan (label `vcan`, run inside UML by tests/vcan/run_in_uml.sh): gimbal-fw as a
#   process on vcan0 against an independent python3-can peer (its own DroneCAN framing and
#   CRC, MIT frames by hand): torque frames, SIGINT shutdown, IMU loss.
# - runtime_fw_needs_imu (label `runtime`): gimbal-fw refuses a configuration without [imu];
#   runtime_fw_* (label `runtime`): bad options and a directory for the configuration.
if(TARGET gimbal_runtime)
  find_package(nlohmann_json 3 REQUIRED)
  gimbal_test(test_runtime SOURCES test_runtime.cpp LIBS gimbal_runtime nlohmann_json::nlohmann_json LABELS runtime)
  target_include_directories(test_runtime PRIVATE ${PROJECT_SOURCE_DIR}/hal)
  if(TARGET gimbal-fw)
    # A configuration without [imu] is refused before the bus is opened (on Linux the IMU comes
    # from the bus; the shipped GM6020 configuration is for a board with its own IMU).
    add_test(NAME runtime_fw_needs_imu
             COMMAND gimbal-fw --config ${PROJECT_SOURCE_DIR}/firmware/targets/linux/configs/gm6020_3axis.toml --duration 0.1)
    set_tests_properties(runtime_fw_needs_imu PROPERTIES LABELS runtime
                         PASS_REGULAR_EXPRESSION "gm6020_3axis.toml: no \\[imu\\] table: gimbal-fw takes the camera IMU from the bus")
    # Bad options are refused before anything opens: a NaN duration (CLI11's ranges let NaN
    # through), an empty or impossible interface name, a directory for the configuration.
    set(_dm ${PROJECT_SOURCE_DIR}/firmware/targets/linux/configs/dm4310_3axis_dronecan_imu.toml)
    add_test(NAME runtime_fw_nan_duration COMMAND gimbal-fw --config ${_dm} --duration nan)
    set_tests_properties(runtime_fw_nan_duration PROPERTIES LABELS runtime PASS_REGULAR_EXPRESSION "--duration: not a finite number")
    add_test(NAME runtime_fw_empty_interface COMMAND gimbal-fw --config ${_dm} --interface "")
    set_tests_properties(runtime_fw_empty_interface PROPERTIES LABELS runtime
                         PASS_REGULAR_EXPRESSION "--interface '': must be 1 to 15 characters")
    add_test(NAME runtime_fw_bad_interface COMMAND gimbal-fw --config ${_dm} --interface "can/0")
    set_tests_properties(runtime_fw_bad_interface PROPERTIES LABELS runtime
                         PASS_REGULAR_EXPRESSION "--interface 'can/0': must not contain '/'")
    add_test(NAME runtime_fw_config_directory COMMAND gimbal-fw --config ${PROJECT_SOURCE_DIR}/firmware)
    set_tests_properties(runtime_fw_config_directory PROPERTIES LABELS runtime
                         PASS_REGULAR_EXPRESSION "firmware: is a directory, not a configuration file")
    # The system's python3 (the Debian package python3-can belongs to it), as the UML guest's PATH finds it.
    find_program(GIMBAL_SYSTEM_PYTHON3 NAMES python3 PATHS /usr/bin /bin NO_DEFAULT_PATH)
    if(GIMBAL_SYSTEM_PYTHON3)
      add_test(NAME runtime_vcan COMMAND ${GIMBAL_SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/vcan_peer.py
               --fw $<TARGET_FILE:gimbal-fw> --config ${CMAKE_CURRENT_SOURCE_DIR}/gimbal_vcan.toml)
      set_tests_properties(runtime_vcan PROPERTIES LABELS vcan TIMEOUT 120)
    endif()
    # The figures of docs/performance.md, not in CI (they need vcan, and the plain ctest presets
    # only exclude the label `vcan`): with -DGIMBAL_VCAN_PERF=ON, label vcan_perf,
    #   GIMBAL_VCAN_LABEL=vcan_perf tests/vcan/run_in_uml.sh build/release
    # gimbal-fw against a small C++ peer (RawIMU at 1 kHz in one FD frame, MIT replies).
    add_executable(runtime_latency_peer EXCLUDE_FROM_ALL latency_peer.cpp)
    target_link_libraries(runtime_latency_peer PRIVATE gimbal_socketcan gimbal_posix gimbal_protocols gimbal_warnings)
    option(GIMBAL_VCAN_PERF "Register the runtime's latency runs on vcan (label vcan_perf)" OFF)
    # What one system call and one vcan frame cost there (the floor under the latency).
    add_executable(runtime_syscall_cost EXCLUDE_FROM_ALL syscall_cost.cpp)
    target_link_libraries(runtime_syscall_cost PRIVATE gimbal_warnings)
    if(GIMBAL_VCAN_PERF)
      add_test(NAME runtime_syscall_cost COMMAND runtime_syscall_cost vcan0)
      set_tests_properties(runtime_syscall_cost PROPERTIES LABELS vcan_perf TIMEOUT 60)
    endif()
    foreach(trigger imu timer)
      if(NOT GIMBAL_VCAN_PERF)
        break()
      endif()
      foreach(rt rt nort)
        add_test(NAME runtime_latency_${trigger}_${rt} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_latency.sh
                 $<TARGET_FILE:gimbal-fw> $<TARGET_FILE:runtime_latency_peer> ${CMAKE_CURRENT_SOURCE_DIR}/gimbal_latency.toml
                 ${trigger} 10 ${rt})
        set_tests_properties(runtime_latency_${trigger}_${rt} PROPERTIES LABELS vcan_perf TIMEOUT 120)
      endforeach()
    endforeach()
  endif()
endif()
