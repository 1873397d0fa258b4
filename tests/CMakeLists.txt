find_package(GTest REQUIRED)
include(GoogleTest)

# gimbal_test(<name> SOURCES ... [LIBS ...] [LABELS ...]): one GoogleTest executable whose
# tests ctest discovers one by one.
function(gimbal_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE GTest::gtest_main gimbal_core gimbal_warnings ${T_LIBS})
  target_compile_definitions(${name} PRIVATE GIMBAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 PROPERTIES LABELS "${T_LABELS}")
endfunction()

foreach(dir core control sim sil host oracles cli)
  if(GIMBAL_TESTS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
if(GIMBAL_BENCHMARKS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/benchmarks/CMakeLists.txt)
  add_subdirectory(benchmarks)
endif()
