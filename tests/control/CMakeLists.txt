# Suites of firmware/control: rate law, pose law and setpoints, estimator, controller and
# supervisor, allocation-freedom of the whole loop. Each runs for float and double.
foreach(suite rate_law pose_setpoint estimator controller loop_allocation)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_${suite}.cpp)
    gimbal_test(test_control_${suite} SOURCES test_${suite}.cpp LIBS gimbal_control gimbal_host LABELS control)
  endif()
endforeach()
