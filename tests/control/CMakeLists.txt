# Suites of firmware/control: rate law, pose law and setpoints, estimator, controller and
# supervisor, allocation-freedom of the whole loop. Each runs for float and double.
set(suites rate_law pose_setpoint estimator controller command_history loop_allocation)
# Cross builds (aarch64) have no URDF reader for the target: the model comes as the constants
# the host's `gimbal model header` generates (GIMBAL_HOST_GIMBAL, as for the MCU images).
if(GIMBAL_HOST)
  set(_model_lib gimbal_host)
else()
  set(GIMBAL_HOST_GIMBAL "" CACHE FILEPATH "The host build's gimbal CLI (generates the model constants)")
  if(NOT GIMBAL_HOST_GIMBAL OR NOT EXISTS "${GIMBAL_HOST_GIMBAL}")
    message(FATAL_ERROR "tests/control without GIMBAL_HOST: GIMBAL_HOST_GIMBAL='${GIMBAL_HOST_GIMBAL}' is not the host's "
                        "gimbal CLI (cmake --preset release && cmake --build --preset release --target gimbal first)")
  endif()
  set(_gen ${CMAKE_CURRENT_BINARY_DIR}/generated)
  add_custom_command(OUTPUT ${_gen}/model_gimbal_yrp.hpp
    COMMAND ${CMAKE_COMMAND} -E make_directory ${_gen}
    COMMAND ${GIMBAL_HOST_GIMBAL} model header --urdf ${PROJECT_SOURCE_DIR}/sim/models/gimbal_yrp.urdf --name gimbal_yrp
            --output ${_gen}/model_gimbal_yrp.hpp
    DEPENDS ${PROJECT_SOURCE_DIR}/sim/models/gimbal_yrp.urdf ${GIMBAL_HOST_GIMBAL}
    COMMENT "gimbal model header: sim/models/gimbal_yrp.urdf (control tests)")
  add_custom_target(test_control_generated_model DEPENDS ${_gen}/model_gimbal_yrp.hpp)
  add_library(test_control_model INTERFACE)
  target_include_directories(test_control_model INTERFACE ${_gen})
  target_compile_definitions(test_control_model INTERFACE GIMBAL_GENERATED_MODEL=1)
  set(_model_lib test_control_model)
endif()
foreach(suite ${suites})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_${suite}.cpp)
    gimbal_test(test_control_${suite} SOURCES test_${suite}.cpp LIBS gimbal_control ${_model_lib} LABELS control)
    if(NOT GIMBAL_HOST)
      add_dependencies(test_control_${suite} test_control_generated_model)
    endif()
  endif()
endforeach()
