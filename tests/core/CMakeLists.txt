# Suites of firmware/core (Lie groups, kinematics, dynamics, allocation-freedom, the seed's
# corrections). Each runs for float and double.
set(suites lie sincos smooth_sign long_division kinematics dynamics allocation seed_corrections)
foreach(suite ${suites})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_${suite}.cpp)
    # The allocation suite defines EIGEN_RUNTIME_NO_MALLOC (tests/support/alloc_hook.hpp): it
    # must not link Eigen code compiled without it.
    if(suite STREQUAL "allocation")
      gimbal_test(test_core_${suite} SOURCES test_${suite}.cpp LABELS core)
    else()
      gimbal_test(test_core_${suite} SOURCES test_${suite}.cpp LIBS gimbal_test_numerics LABELS core)
    endif()
  endif()
endforeach()
