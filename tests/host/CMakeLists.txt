gimbal_test(test_urdf_model SOURCES test_urdf_model.cpp LIBS gimbal_host)
