# Suites of firmware/core (Lie groups, kinematics, dynamics, allocation-freedom, the seed's
# corrections). Each runs for float and double.
foreach(suite lie sincos kinematics dynamics allocation seed_corrections)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_${suite}.cpp)
    gimbal_test(test_core_${suite} SOURCES test_${suite}.cpp LABELS core)
  endif()
endforeach()
