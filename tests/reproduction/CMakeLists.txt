# The measured claims of docs/reproduction.md's outcome table (patterns (a)-(d)), on the library.
get_filename_component(kudaku_repro_root ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)
kudaku_add_test(test_reproduction test_patterns.cpp)
target_include_directories(test_reproduction PRIVATE ${kudaku_repro_root}/tools)
target_link_libraries(test_reproduction PRIVATE kudaku_core kudaku_config)
target_compile_definitions(test_reproduction PRIVATE KUDAKU_SOURCE_DIR="${kudaku_repro_root}")
