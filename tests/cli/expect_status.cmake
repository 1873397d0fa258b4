# Runs a command and checks its exit status and stderr: a ctest helper for the CLI's refusals.
#   cmake -DCMD=<;-list> -DSTATUS=<n> -DSTDERR=<regex> [-DSTDOUT_FILE=/dev/full] -P expect_status.cmake
if(NOT DEFINED STDOUT_FILE)
  set(STDOUT_FILE /dev/null)
endif()
execute_process(COMMAND ${CMD} RESULT_VARIABLE rc OUTPUT_FILE ${STDOUT_FILE} ERROR_VARIABLE err TIMEOUT 60)
if(NOT rc STREQUAL "${STATUS}")
  message(FATAL_ERROR "exit status ${rc}, expected ${STATUS}; stderr:\n${err}")
endif()
if(NOT err MATCHES "${STDERR}")
  message(FATAL_ERROR "stderr does not match '${STDERR}':\n${err}")
endif()
