# sim/: the plant simulator (sim/plant: freestanding, so an MCU image can carry it), the SIL
# runner and the host CLI `gimbal` (sim/cli), scenarios (sim/scenarios) and models (sim/models).
add_subdirectory(plant)
if(GIMBAL_HOST)
  add_subdirectory(emulated)
  add_subdirectory(sil)
  add_subdirectory(cli)
endif()
# sim/targets: images that run the loop against the compiled-in plant (QEMU), and the host
# build of the same run (their reference).
if(GIMBAL_BARE_METAL OR GIMBAL_HOST)
  add_subdirectory(targets)
endif()
