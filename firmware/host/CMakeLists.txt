# firmware/host: what only OS targets need: URDF import (urdfdom), the strict TOML reader
# (toml++) shared by the scenarios and gimbal.toml, the CAN system configuration. Exceptions
# allowed here.
find_package(urdfdom REQUIRED)
find_package(console_bridge REQUIRED)
find_package(tomlplusplus REQUIRED)
# TinyXML: the parser urdfdom itself uses (it comes with liburdfdom-dev's dependencies); the
# loader re-reads each link's <inertial> with it, since urdfdom drops one it cannot read.
find_path(GIMBAL_TINYXML_INCLUDE_DIR tinyxml.h REQUIRED)
find_library(GIMBAL_TINYXML_LIBRARY tinyxml REQUIRED)
add_library(gimbal_host STATIC urdf_model.cpp toml_reader.cpp can_config.cpp controller_config.cpp)
target_include_directories(gimbal_host PUBLIC ${PROJECT_SOURCE_DIR}/firmware)
target_include_directories(gimbal_host SYSTEM PRIVATE ${urdfdom_INCLUDE_DIRS} ${console_bridge_INCLUDE_DIRS}
                           ${GIMBAL_TINYXML_INCLUDE_DIR})
target_link_libraries(gimbal_host PUBLIC gimbal_core gimbal_hal gimbal_protocols tomlplusplus::tomlplusplus
                      PRIVATE ${urdfdom_LIBRARIES} ${console_bridge_LIBRARIES} ${GIMBAL_TINYXML_LIBRARY} gimbal_warnings)
