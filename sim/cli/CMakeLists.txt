# The host CLI `gimbal`: one source file per subcommand (dynamics_command.cpp, ...), the
# shared JSON field helpers in json_fields.cpp, the argument parser in main.cpp.
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

add_library(gimbal_cli_commands STATIC
  dynamics_command.cpp
  sim_command.cpp
  json_fields.cpp)
target_include_directories(gimbal_cli_commands PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gimbal_cli_commands
  PUBLIC gimbal_host gimbal_core gimbal_sil CLI11::CLI11 nlohmann_json::nlohmann_json
  PRIVATE gimbal_warnings)

add_executable(gimbal main.cpp)
target_link_libraries(gimbal PRIVATE gimbal_cli_commands gimbal_warnings)
target_compile_definitions(gimbal PRIVATE GIMBAL_VERSION="${PROJECT_VERSION}")
