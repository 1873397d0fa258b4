# Runs a command and checks its exit status and stderr: a ctest helper for the CLI's refusals.
#   cmake -DCMD=<;-list> -DSTATUS=<n> -DSTDERR=<regex> [-DSTDOUT_FILE=/dev/full] -P expect_status.cmake
# With -DSTDOUT=<regex> (and optionally -DNOT_STDOUT=<regex>) stdout is captured and must match
# (and must not match).
if(NOT DEFINED STDOUT_FILE)
  set(STDOUT_FILE /dev/null)
endif()
if(DEFINED STDOUT)
  execute_process(COMMAND ${CMD} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err TIMEOUT 60)
else()
  execute_process(COMMAND ${CMD} RESULT_VARIABLE rc OUTPUT_FILE ${STDOUT_FILE} ERROR_VARIABLE err TIMEOUT 60)
endif()
if(NOT rc STREQUAL "${STATUS}")
  message(FATAL_ERROR "exit status ${rc}, expected ${STATUS}; stderr:\n${err}")
endif()
if(NOT err MATCHES "${STDERR}")
  message(FATAL_ERROR "stderr does not match '${STDERR}':\n${err}")
endif()
if(DEFINED STDOUT AND NOT out MATCHES "${STDOUT}")
  message(FATAL_ERROR "stdout does not match '${STDOUT}':\n${out}")
endif()
if(DEFINED NOT_STDOUT AND out MATCHES "${NOT_STDOUT}")
  message(FATAL_ERROR "stdout matches '${NOT_STDOUT}', which it must not:\n${out}")
endif()
