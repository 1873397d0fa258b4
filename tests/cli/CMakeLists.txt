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
