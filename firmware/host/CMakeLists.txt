# firmware/host: what only OS targets need (URDF import). Exceptions allowed here.
find_package(urdfdom REQUIRED)
find_package(console_bridge REQUIRED)
add_library(gimbal_host STATIC urdf_model.cpp)
target_include_directories(gimbal_host PUBLIC ${PROJECT_SOURCE_DIR}/firmware)
target_include_directories(gimbal_host SYSTEM PRIVATE ${urdfdom_INCLUDE_DIRS} ${console_bridge_INCLUDE_DIRS})
target_link_libraries(gimbal_host PUBLIC gimbal_core PRIVATE ${urdfdom_LIBRARIES} ${console_bridge_LIBRARIES} gimbal_warnings)
