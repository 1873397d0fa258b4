# The emulated CAN devices (sim/emulated/) against a test peer on the in-process loopback network.
# One executable, double and N = 3 only.
gimbal_test(test_emulated SOURCES test_emulated.cpp LIBS gimbal_emulated gimbal_protocols gimbal_host LABELS emulated)

# `gimbal emulate` end to end: a short run on the loopback bus writes a candump log that
# `gimbal can decode` (the codecs' decoders and its own DroneCAN receiver) decodes completely:
# 0.3 s = 300 GM6020 feedbacks + 3 heartbeats + 300 encoder estimates (the built-in ODrive's
# encoder_rate_hz, 1 kHz) + 300 RawIMU transfers of 7 frames each = 2703 frames and 903
# messages (a lost or undecodable frame changes the counts).
if(TARGET gimbal)
  set(_log ${CMAKE_CURRENT_BINARY_DIR}/emulate_cli.log)
  add_test(NAME emulate_cli_run
           COMMAND gimbal emulate --bus loopback --scenario ${PROJECT_SOURCE_DIR}/sim/scenarios/fault.toml
                   --duration 0.3 --drivers mit,gm6020,odrive --candump ${_log})
  set_tests_properties(emulate_cli_run PROPERTIES LABELS "emulated;cli" FIXTURES_SETUP emulate_log
                       PASS_REGULAR_EXPRESSION "gm6020  sent 300,.*odrive  sent 303,.*RawIMU 300 transfers")
  add_test(NAME emulate_cli_decode
           COMMAND gimbal can decode --gm6020 --odrive all --mit 1@0x11=dm4310-24v ${_log})
  set_tests_properties(emulate_cli_decode PROPERTIES LABELS "emulated;cli" FIXTURES_REQUIRED emulate_log
                       PASS_REGULAR_EXPRESSION "2703 lines, 2703 frames, 903 messages decoded")
  # gimbal.toml instead of the built-in configuration: the test config's RawIMU at 500 Hz.
  set(_fs ${PROJECT_SOURCE_DIR}/tests/fullstack)
  add_test(NAME emulate_cli_config
           COMMAND gimbal emulate --bus loopback --scenario ${_fs}/hover_short.toml --config ${_fs}/gimbal_vcan.toml
                   --duration 0.5 --json)
  set_tests_properties(emulate_cli_config PROPERTIES LABELS "emulated;cli"
                       PASS_REGULAR_EXPRESSION "\"fd\":true.*\"raw_imu_transfers\":250")
  # --latency-us longer than 512 frames' worth: the full delay line refuses the devices' sends,
  # and the counts say so (0.2 s of 7-frame RawIMU transfers, none due before the run ends).
  add_test(NAME emulate_cli_delay_line_full
           COMMAND gimbal emulate --bus loopback --scenario ${_fs}/hover_short.toml --duration 0.2 --latency-us 300000 --json)
  set_tests_properties(emulate_cli_delay_line_full PROPERTIES LABELS "emulated;cli"
                       PASS_REGULAR_EXPRESSION "\"delay_line\":{\"held_at_end\":512,\"refused_by_bus_when_due\":0}.*\"frames\":512,[^}]*\"refused_by_bus\":888}")
  # --drivers / --fd describe the built-in configuration: refused with --config.
  add_test(NAME emulate_cli_config_conflict
           COMMAND gimbal emulate --scenario ${_fs}/hover_short.toml --config ${_fs}/gimbal_vcan.toml --fd)
  set_tests_properties(emulate_cli_config_conflict PROPERTIES LABELS "emulated;cli"
                       PASS_REGULAR_EXPRESSION "--drivers and --fd describe the built-in configuration")
  # This machine's kernel has no CAN: --can is refused with the reason and the pointer at the
  # UML harness (a kernel with vcan0 runs 0.1 s instead). The vcan run: tests/fullstack/.
  # Numbers out of range (NaN, inf, a step that would never end) are refused with exit status 2
  # and the option's name, before anything runs.
  set(_expect ${PROJECT_SOURCE_DIR}/tests/cli/expect_status.cmake)
  set(_scn ${_fs}/hover_short.toml)
  foreach(_case "step-ms;1e-9" "step-ms;nan" "duration;-1" "duration;nan" "duration;inf" "duration;1e300"
                "latency-us;nan" "latency-us;1e300" "lockstep-timeout;nan" "reply-us;inf")
    list(GET _case 0 _opt)
    list(GET _case 1 _val)
    add_test(NAME emulate_cli_bad_${_opt}_${_val}
             COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:gimbal>;emulate;--scenario;${_scn};--json;--${_opt};${_val}"
                     -DSTATUS=2 "-DSTDERR=gimbal emulate: --${_opt} must be in " -P ${_expect})
    set_tests_properties(emulate_cli_bad_${_opt}_${_val} PROPERTIES LABELS "emulated;cli")
  endforeach()
  # A failed write to stdout is reported: exit status 3, as for the candump log.
  add_test(NAME emulate_cli_stdout_full
           COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:gimbal>;emulate;--scenario;${_scn};--json;--duration;0.05"
                   -DSTATUS=3 "-DSTDERR=gimbal emulate: cannot write the output: " -DSTDOUT_FILE=/dev/full -P ${_expect})
  set_tests_properties(emulate_cli_stdout_full PROPERTIES LABELS "emulated;cli")
  add_test(NAME emulate_cli_socketcan_no_can
           COMMAND gimbal emulate --can vcan0 --scenario ${_fs}/hover_short.toml --config ${_fs}/gimbal_vcan.toml --duration 0.1)
  set_tests_properties(emulate_cli_socketcan_no_can PROPERTIES LABELS "emulated;cli"
                       PASS_REGULAR_EXPRESSION "this kernel has no CAN: run the SocketCAN tests in User-Mode Linux|emulated 0.1 s")
endif()
