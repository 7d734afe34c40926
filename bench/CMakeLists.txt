# Google Benchmark programs: numbers to report, never pass/fail tests.
add_executable(bench_step bench_step.cpp)
target_link_libraries(bench_step PRIVATE kudaku_core kudaku_config benchmark::benchmark)
target_compile_definitions(bench_step PRIVATE KUDAKU_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_subdirectory(bullet)
# Step time against lattice size on one and two threads, with the per-phase breakdown.
add_executable(bench_scaling bench_scaling.cpp)
target_link_libraries(bench_scaling PRIVATE kudaku_core benchmark::benchmark)

# The cost of one contact list build at fixed states of a scene.
add_executable(bench_list_build bench_list_build.cpp)
target_link_libraries(bench_list_build PRIVATE kudaku_core kudaku_config benchmark::benchmark)
target_compile_definitions(bench_list_build PRIVATE KUDAKU_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The cost of a WorldSnapshot: the tick's copy, the snapshot thread's encoding, the size.
add_executable(bench_snapshot bench_snapshot.cpp)
target_link_libraries(bench_snapshot PRIVATE kudaku_world_snapshot kudaku_config benchmark::benchmark)
target_compile_definitions(bench_snapshot PRIVATE KUDAKU_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
