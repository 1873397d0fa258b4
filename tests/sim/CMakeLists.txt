# Suites of sim/plant. Each runs for float and double.
# Generators, sensor models, model perturbation, tool kinematics (no plant integration).
gimbal_test(test_sim_models SOURCES test_sim_models.cpp LIBS gimbal_plant gimbal_host LABELS sim)

# The plant's instantiations compiled under the firmware discipline (no exceptions, no RTTI,
# EIGEN_NO_MALLOC), linked into the plant suite, which also counts heap calls while it runs.
add_library(gimbal_plant_freestanding_check STATIC plant_freestanding.cpp)
target_link_libraries(gimbal_plant_freestanding_check PRIVATE gimbal_plant gimbal_warnings gimbal_freestanding)
target_compile_definitions(gimbal_plant_freestanding_check PRIVATE EIGEN_NO_MALLOC)

gimbal_test(test_sim_plant SOURCES test_sim_plant.cpp
  LIBS gimbal_plant gimbal_host gimbal_plant_freestanding_check LABELS sim)
