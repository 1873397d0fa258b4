# Tests of the host CLI `gimbal` (sim/cli): they run the built binary.
if(TARGET gimbal)
  find_package(nlohmann_json 3 REQUIRED)
  gimbal_test(test_cli_dynamics SOURCES test_cli_dynamics.cpp
              LIBS gimbal_host nlohmann_json::nlohmann_json LABELS cli)
  target_compile_definitions(test_cli_dynamics PRIVATE
    GIMBAL_CLI_EXE="$<TARGET_FILE:gimbal>" GIMBAL_PROJECT_VERSION="${PROJECT_VERSION}")
  add_dependencies(test_cli_dynamics gimbal)
endif()
# These two drive the gimbal binary as a process: under the sanitisers that binary is the one
# instrumented; the drivers themselves are compiled without (about 60 s of ASan build saved).
function(gimbal_cli_driver_uninstrumented target)
  if(GIMBAL_SANITIZE AND TARGET ${target})
    target_compile_options(${target} PRIVATE -fno-sanitize=all)
  endif()
endfunction()
gimbal_cli_driver_uninstrumented(test_cli_dynamics)

# `gimbal model header`: the shipped gimbal's model generated as constants at build time, then
# compiled into a test that compares it with the model loaded from the same URDF.
if(TARGET gimbal)
  set(generated ${CMAKE_CURRENT_BINARY_DIR}/generated/model_gimbal_yrp.hpp)
  add_custom_command(OUTPUT ${generated}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/generated
    COMMAND $<TARGET_FILE:gimbal> model header --urdf ${PROJECT_SOURCE_DIR}/sim/models/gimbal_yrp.urdf
            --name gimbal_yrp --output ${generated}
    DEPENDS gimbal ${PROJECT_SOURCE_DIR}/sim/models/gimbal_yrp.urdf
    COMMENT "gimbal model header: sim/models/gimbal_yrp.urdf")
  gimbal_test(test_cli_model SOURCES test_cli_model.cpp ${generated} LIBS gimbal_host LABELS cli)
  target_include_directories(test_cli_model PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
  target_compile_definitions(test_cli_model PRIVATE GIMBAL_CLI_EXE="$<TARGET_FILE:gimbal>")
endif()
gimbal_cli_driver_uninstrumented(test_cli_model)

# `gimbal sim`: output that cannot be written is reported with exit status 3 and the true
# reason: stdout on a full device, a plot in a directory that does not exist (refused before
# the run, not blamed on gnuplot).
if(TARGET gimbal)
  set(_expect ${CMAKE_CURRENT_SOURCE_DIR}/expect_status.cmake)
  set(_scn ${CMAKE_CURRENT_SOURCE_DIR}/tiny_run.toml)  # 0.2 s simulated: quick under the sanitizers
  add_test(NAME sim_cli_stdout_full
           COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:gimbal>;sim;--scenario;${_scn};--json;--no-progress"
                   -DSTATUS=3 "-DSTDERR=gimbal sim: cannot write the output: " -DSTDOUT_FILE=/dev/full -P ${_expect})
  add_test(NAME sim_cli_plot_unwritable
           COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:gimbal>;sim;--scenario;${_scn};--plot;/nonexistent/x.png"
                   -DSTATUS=3 "-DSTDERR=gimbal sim: cannot write the plot /nonexistent/x.png: the directory /nonexistent does not exist"
                   -P ${_expect})
  # --compare prints two tables, the second as plainly as the first (it took the first's
  # precision and printed "1e+03 Hz control").
  add_test(NAME sim_cli_compare_tables
           COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:gimbal>;sim;--scenario;${_scn};--compare;--no-progress"
                   -DSTATUS=0 "-DSTDERR=^$"
                   "-DSTDOUT=loop      computed_torque, double, 500 Hz control, 1000 Hz plant.*loop      pid_only, double, 500 Hz control, 1000 Hz plant"
                   "-DNOT_STDOUT=e\\+0" -P ${_expect})
  set_tests_properties(sim_cli_stdout_full sim_cli_plot_unwritable sim_cli_compare_tables PROPERTIES LABELS cli)
endif()

# `gimbal sim`: contradictory options are refused (exit status 2), not resolved silently.
if(TARGET gimbal)
  set(_n 0)
  foreach(_case "--compare;--baseline" "--compare;--rate-law;pid_only" "--baseline;--rate-law;computed_torque"
                "--reply-us;50")
    math(EXPR _n "${_n} + 1")
    add_test(NAME sim_cli_conflict_${_n}
             COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:gimbal>;sim;--scenario;${_scn};${_case}"
                     -DSTATUS=2 "-DSTDERR=gimbal sim: --" -P ${_expect})
    set_tests_properties(sim_cli_conflict_${_n} PROPERTIES LABELS cli)
  endforeach()
endif()
