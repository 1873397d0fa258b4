# The full-stack tests (docs/emulation.md):
# - fullstack_sil_can (label sil): `gimbal sim --can-config` on the short hover, in-process;
# - fullstack_sil_mit_spin (label sil): the same on spin_mit.toml with the shipped Damiao MIT
#   configuration (a continuous yaw past the MIT position range);
# - emulate_vcan (label vcan, inside UML): `gimbal emulate --can vcan0` alone for 1 s;
# - fullstack_vcan (label vcan, inside UML): `gimbal emulate --can vcan0 --lockstep` and
#   `gimbal-fw --lockstep` as two processes in simulated time (hal/lockstep.hpp), plain and under
#   a cangen flood, against the in-process run (run_fullstack.sh, check.py);
# - fullstack_vcan_gm6020 (label vcan, inside UML): the same, unflooded, with GM6020 motors and
#   an IMU off the control grid (the lockstep stamps);
# - fullstack_vcan_odrive (label vcan, inside UML): the same with the shipped ODrive
#   configuration (a 333 Hz loop: its ticks off the millisecond grid);
# - fullstack_vcan_realtime (label vcan, opt-in: -DGIMBAL_FULLSTACK_VCAN=ON): the same on the
#   wall clock. Opt-in because User-Mode Linux on a loaded 2-core machine does not pace two
#   500 Hz processes (docs/performance.md, "Full-stack SIL over CAN").
option(GIMBAL_FULLSTACK_VCAN "Register the real-time two-process full-stack test on vcan (inside UML)" OFF)
set(_fs ${CMAKE_CURRENT_SOURCE_DIR})
if(TARGET gimbal)
  add_test(NAME fullstack_sil_can
           COMMAND gimbal sim --scenario ${_fs}/hover_short.toml --can-config ${_fs}/gimbal_vcan.toml --json --no-progress)
  set_tests_properties(fullstack_sil_can PROPERTIES LABELS "sil;cli"
                       PASS_REGULAR_EXPRESSION "\"can\":.*\"hold_error_deg\".*\"control_hz\":500.0.*\"expectations_met\":true")
  # A continuous yaw on Damiao MIT drives turned past the reply's +-12.5 rad range (unwrapped by
  # the drives) at 120 deg/s with autopilot aiding over a 333 Hz bus (the joint states carried to
  # the tick's instant): spin_mit.toml's bound, 0.15 deg (28 deg and 0.25 deg without either).
  add_test(NAME fullstack_sil_mit_spin
           COMMAND gimbal sim --scenario ${_fs}/spin_mit.toml
                   --can-config ${PROJECT_SOURCE_DIR}/firmware/targets/linux/configs/dm4310_3axis_dronecan_imu.toml
                   --json --no-progress)
  set_tests_properties(fullstack_sil_mit_spin PROPERTIES LABELS "sil;cli"
                       PASS_REGULAR_EXPRESSION "\"expectations_met\":true")
endif()
if(TARGET gimbal AND TARGET gimbal_socketcan AND TARGET gimbal_posix)
  # The emulator alone on vcan0 in real time: RawIMU at 500 Hz for 1 plant second.
  add_test(NAME emulate_vcan
           COMMAND gimbal emulate --can vcan0 --scenario ${_fs}/hover_short.toml --config ${_fs}/gimbal_vcan.toml
                   --duration 1 --json)
  set_tests_properties(emulate_vcan PROPERTIES LABELS vcan TIMEOUT 30
                       PASS_REGULAR_EXPRESSION "\"raw_imu_transfers\":500.*\"realtime\":true.*\"tx_frames\":50[0-9]")
  if(TARGET gimbal-fw)
    add_test(NAME fullstack_vcan
             COMMAND ${_fs}/run_fullstack.sh $<TARGET_FILE:gimbal> ${_fs}/hover_short.toml ${_fs}/gimbal_vcan.toml
                     ${CMAKE_CURRENT_BINARY_DIR}/run -- $<TARGET_FILE:gimbal-fw>)
    set_tests_properties(fullstack_vcan PROPERTIES LABELS vcan TIMEOUT 100)
    # GM6020 group frames at 1 kHz with a classic multi-frame RawIMU at 333 Hz (gm6020_vcan.toml:
    # the shipped gm6020_3axis.toml plus the bus IMU gimbal-fw needs), in lockstep, unflooded.
    add_test(NAME fullstack_vcan_gm6020
             COMMAND ${_fs}/run_fullstack.sh $<TARGET_FILE:gimbal> ${_fs}/hover_short.toml ${_fs}/gm6020_vcan.toml
                     ${CMAKE_CURRENT_BINARY_DIR}/run_gm6020 -- $<TARGET_FILE:gimbal-fw>)
    set_tests_properties(fullstack_vcan_gm6020 PROPERTIES LABELS vcan TIMEOUT 100 ENVIRONMENT FULLSTACK_NO_FLOOD=1)
    # The shipped ODrive configuration: a 333 Hz loop and IMU, torque mode, encoder estimates.
    add_test(NAME fullstack_vcan_odrive
             COMMAND ${_fs}/run_fullstack.sh $<TARGET_FILE:gimbal> ${_fs}/hover_short.toml
                     ${PROJECT_SOURCE_DIR}/firmware/targets/linux/configs/odrive_3axis.toml
                     ${CMAKE_CURRENT_BINARY_DIR}/run_odrive -- $<TARGET_FILE:gimbal-fw>)
    set_tests_properties(fullstack_vcan_odrive PROPERTIES LABELS vcan TIMEOUT 100 ENVIRONMENT FULLSTACK_NO_FLOOD=1)
  endif()
endif()
