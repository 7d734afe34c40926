# Google Benchmark programs: numbers to report, never pass/fail tests.
add_executable(bench_step bench_step.cpp)
target_link_libraries(bench_step PRIVATE kudaku_core kudaku_config benchmark::benchmark)
target_compile_definitions(bench_step PRIVATE KUDAKU_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_subdirectory(bullet)
