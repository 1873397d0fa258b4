# hal/: the interfaces the loop talks to (freestanding, header-only) and, with issue 4, the
# protocol codecs and CAN backends.
add_library(gimbal_hal INTERFACE)
target_include_directories(gimbal_hal INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(gimbal_hal INTERFACE Eigen3::Eigen)
