# Independent dynamics oracles (MuJoCo, Orocos KDL) and the cross-checks that use them.
# Test-only. Third-party headers come in through imported targets, i.e. as SYSTEM
# includes (MuJoCo, KDL, urdfdom and TinyXML headers all live under /usr/include anyway),
# so the project's -Werror never sees their warnings.
if(NOT GIMBAL_ORACLES)
  return()
endif()

find_package(PkgConfig REQUIRED)
pkg_check_modules(OROCOS_KDL REQUIRED IMPORTED_TARGET orocos-kdl)
find_package(urdfdom REQUIRED)
# TinyXML: the parser urdfdom itself uses (its header comes with liburdfdom-dev's
# dependencies); the MuJoCo oracle edits the URDF text with it.
find_path(GIMBAL_TINYXML_INCLUDE_DIR tinyxml.h REQUIRED)
find_library(GIMBAL_TINYXML_LIBRARY tinyxml REQUIRED)

# MuJoCo's CMake package needs libqhull-dev; fall back to the bare library.
find_package(mujoco CONFIG QUIET)
if(TARGET mujoco::mujoco)
  set(GIMBAL_MUJOCO_TARGET mujoco::mujoco)
else()
  find_library(GIMBAL_MUJOCO_LIBRARY mujoco REQUIRED)
  add_library(gimbal_mujoco_lib INTERFACE)
  target_link_libraries(gimbal_mujoco_lib INTERFACE ${GIMBAL_MUJOCO_LIBRARY})
  set(GIMBAL_MUJOCO_TARGET gimbal_mujoco_lib)
endif()

add_library(gimbal_oracles STATIC mujoco_oracle.cpp kdl_oracle.cpp)
target_include_directories(gimbal_oracles PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(gimbal_oracles SYSTEM PRIVATE ${GIMBAL_TINYXML_INCLUDE_DIR})
target_link_libraries(gimbal_oracles
  PUBLIC Eigen3::Eigen
  PRIVATE ${GIMBAL_MUJOCO_TARGET} PkgConfig::OROCOS_KDL urdfdom::urdfdom_model ${GIMBAL_TINYXML_LIBRARY}
          gimbal_warnings)
# KDL's packaged library is built without AVX; code including its headers must match, and
# so must everything that exchanges heap-allocated Eigen objects with this library (Eigen's
# aligned allocator differs with AVX): PUBLIC, so the test executables inherit it.
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag(-mno-avx GIMBAL_HAVE_MNO_AVX)
if(GIMBAL_HAVE_MNO_AVX)
  target_compile_options(gimbal_oracles PUBLIC -mno-avx)
endif()

gimbal_test(test_oracles_agree
  SOURCES test_oracles_agree.cpp
  LIBS gimbal_oracles ${GIMBAL_MUJOCO_TARGET}
  LABELS oracles)

# The core-vs-oracle comparison needs the URDF loader (firmware/host, target gimbal_host).
if(TARGET gimbal_host)
  gimbal_test(test_core_vs_oracles
    SOURCES test_core_vs_oracles.cpp
    LIBS gimbal_oracles gimbal_host
    LABELS oracles)
endif()
