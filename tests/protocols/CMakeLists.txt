# Suites of the CAN protocol codecs (hal/protocols/): known-answer vectors (vectors/, copied
# from the team's shared folder; see vectors/README.md), round trips for float and double,
# malformed input with each reject reason counted.
foreach(suite primitives motors dronecan allocation)
  gimbal_test(test_protocols_${suite} SOURCES test_${suite}.cpp LIBS gimbal_protocols LABELS protocols)
endforeach()

# `gimbal can decode` (sim/cli/can_command.cpp) run as a program on candump logs.
if(TARGET gimbal)
  find_package(nlohmann_json 3 REQUIRED)
  gimbal_test(test_cli_can_decode SOURCES test_cli_can_decode.cpp
              LIBS gimbal_protocols nlohmann_json::nlohmann_json LABELS "protocols;cli")
  target_compile_definitions(test_cli_can_decode PRIVATE GIMBAL_CLI_EXE="$<TARGET_FILE:gimbal>")
  add_dependencies(test_cli_can_decode gimbal)
endif()
