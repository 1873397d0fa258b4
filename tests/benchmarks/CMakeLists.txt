find_package(benchmark REQUIRED)
add_executable(bench_dynamics bench_dynamics.cpp)
target_link_libraries(bench_dynamics PRIVATE benchmark::benchmark gimbal_host gimbal_core gimbal_warnings)
target_compile_definitions(bench_dynamics PRIVATE GIMBAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
