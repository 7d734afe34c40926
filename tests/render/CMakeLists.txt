kudaku_add_test(test_render test_render.cpp test_snapshot_cli.cpp test_render_solids.cpp)
target_link_libraries(test_render PRIVATE kudaku_render_world kudaku_config
                      nlohmann_json::nlohmann_json)
target_compile_definitions(test_render PRIVATE
  KUDAKU_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  KUDAKU_SIM_BIN="$<TARGET_FILE:kudaku-sim>")
add_dependencies(test_render kudaku-sim)
target_include_directories(test_render PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
