# The hover run of the plant images, built for the host (float): tests/targets compares the
# QEMU image's summary with this one's. The model comes as the same generated constants, made
# by this build's gimbal CLI.
set(_gen ${CMAKE_CURRENT_BINARY_DIR}/generated)
add_custom_command(OUTPUT ${_gen}/model_gimbal_yrp.hpp
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_gen}
  COMMAND gimbal model header --urdf ${PROJECT_SOURCE_DIR}/sim/models/gimbal_yrp.urdf --name gimbal_yrp
          --output ${_gen}/model_gimbal_yrp.hpp
  DEPENDS ${PROJECT_SOURCE_DIR}/sim/models/gimbal_yrp.urdf gimbal
  COMMENT "gimbal model header: sim/models/gimbal_yrp.urdf (host hover run)")
add_executable(gimbal_hover_host hover_host.cpp ${_gen}/model_gimbal_yrp.hpp)
target_include_directories(gimbal_hover_host PRIVATE ${_gen})
target_link_libraries(gimbal_hover_host PRIVATE gimbal_control gimbal_plant gimbal_warnings)
target_compile_options(gimbal_hover_host PRIVATE -O2)
