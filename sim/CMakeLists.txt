# sim/: host-side tools. The `gimbal` command-line program lives in sim/cli.
if(GIMBAL_HOST)
  add_subdirectory(cli)
endif()
