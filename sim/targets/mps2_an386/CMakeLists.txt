# The QEMU mps2-an386 (Cortex-M4F) image: the float loop against the compiled-in plant. Run:
# qemu-system-arm -M mps2-an386 -nographic -semihosting -icount shift=0 -kernel gimbal_mps2_an386.elf
# (the plant computes its time in double, so this image is not checked for double-freedom;
# gimbal_loop_m4f is).
add_executable(gimbal_mps2_an386 run_loop.cpp)
target_link_libraries(gimbal_mps2_an386 PRIVATE gimbal_control gimbal_plant gimbal_warnings gimbal_freestanding)
target_compile_definitions(gimbal_mps2_an386 PRIVATE EIGEN_NO_MALLOC EIGEN_NO_DEBUG)
gimbal_image(gimbal_mps2_an386 0x4000)
