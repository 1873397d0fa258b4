# The host CLI `gimbal`: one source file per subcommand (dynamics_command.cpp, ...), the
# shared JSON field helpers in json_fields.cpp, the output check in output.cpp, the argument parser in main.cpp.
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

add_library(gimbal_cli_commands STATIC
  dynamics_command.cpp
  sim_command.cpp
  can_command.cpp
  can_check.cpp
  emulate_command.cpp
  model_command.cpp
  json_fields.cpp
  output.cpp)
target_include_directories(gimbal_cli_commands PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gimbal_cli_commands
  PUBLIC gimbal_host gimbal_core gimbal_sil gimbal_protocols gimbal_emulated CLI11::CLI11 nlohmann_json::nlohmann_json
  PRIVATE gimbal_warnings)
# `gimbal emulate --can IFACE`: the SocketCAN bus and the real-time pacing (Linux only).
if(TARGET gimbal_socketcan AND TARGET gimbal_posix)
  target_link_libraries(gimbal_cli_commands PRIVATE gimbal_socketcan gimbal_posix)
  target_compile_definitions(gimbal_cli_commands PRIVATE GIMBAL_HAVE_SOCKETCAN=1)
endif()

# JSON parsing and printing dominate `gimbal dynamics` (docs/cli.md); its seven instantiations
# of the dynamics (N = 1..7) are compiled at -O1 to keep CI builds short.
# Under the sanitizers (-O1 everywhere) it is compiled at -O0: the CLI tests feed it a few lines.
if(GIMBAL_SANITIZE)
  set_source_files_properties(dynamics_command.cpp PROPERTIES COMPILE_OPTIONS -O0)
else()
  set_source_files_properties(dynamics_command.cpp PROPERTIES COMPILE_OPTIONS -O1)
endif()

add_executable(gimbal main.cpp)
target_link_libraries(gimbal PRIVATE gimbal_cli_commands gimbal_warnings)
target_compile_definitions(gimbal PRIVATE GIMBAL_VERSION="${PROJECT_VERSION}")
