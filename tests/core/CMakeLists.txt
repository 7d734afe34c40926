kudaku_add_test(test_core
  test_lattice.cpp
  test_spring_law.cpp
  test_world.cpp
  test_contact_list.cpp
  test_classify.cpp
  test_tool.cpp
  test_kernels.cpp
  test_state.cpp
  test_stability.cpp
  test_surface.cpp
  test_friction.cpp)
target_link_libraries(test_core PRIVATE kudaku_core)
target_include_directories(test_core PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
# test_world.cpp replaces operator new/delete with malloc/free to count allocations
# (tests/support/count_new.hpp); GCC cannot see that the pair matches.
set_source_files_properties(test_world.cpp PROPERTIES COMPILE_OPTIONS -Wno-mismatched-new-delete)

# Multi-threaded stepping: its own program, since it also replaces operator new to count
# allocations (of every thread); run alone so that its two threads have the two cores.
kudaku_add_serial_test(test_core_threads test_threads.cpp)
target_link_libraries(test_core_threads PRIVATE kudaku_core)
target_include_directories(test_core_threads PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
set_source_files_properties(test_threads.cpp PROPERTIES COMPILE_OPTIONS -Wno-mismatched-new-delete)
