# sim/plant: the plant simulator (true dynamics, base motion, IMU, encoders, motors, faults).
# Freestanding and header-only: an MCU image can carry it (users write
# #include "sim/plant/plant.hpp").
add_library(gimbal_plant INTERFACE)
target_include_directories(gimbal_plant INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(gimbal_plant INTERFACE gimbal_core gimbal_hal)
