# Tests of the host CLI `gimbal` (sim/cli): they run the built binary.
if(TARGET gimbal)
  find_package(nlohmann_json 3 REQUIRED)
  gimbal_test(test_cli_dynamics SOURCES test_cli_dynamics.cpp
              LIBS gimbal_host nlohmann_json::nlohmann_json LABELS cli)
  target_compile_definitions(test_cli_dynamics PRIVATE
    GIMBAL_CLI_EXE="$<TARGET_FILE:gimbal>" GIMBAL_PROJECT_VERSION="${PROJECT_VERSION}")
  add_dependencies(test_cli_dynamics gimbal)
endif()
