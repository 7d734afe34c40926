kudaku_add_test(test_scenes test_scenes.cpp)
target_link_libraries(test_scenes PRIVATE kudaku_core kudaku_common kudaku_config
                      nlohmann_json::nlohmann_json)
target_compile_definitions(test_scenes PRIVATE
  KUDAKU_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  KUDAKU_SIM_BIN="$<TARGET_FILE:kudaku-sim>")
add_dependencies(test_scenes kudaku-sim)

# Pinned golden state hashes of the shipped scenes on 1, 2 and 3 threads; serial, so that its
# threads have the cores.
kudaku_add_serial_test(test_golden test_golden.cpp)
target_link_libraries(test_golden PRIVATE kudaku_core kudaku_common kudaku_config)
target_include_directories(test_golden PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
target_compile_definitions(test_golden PRIVATE KUDAKU_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# What LOAD_SCENE estimates of a scene before building it (app/scene_catalog.cpp).
kudaku_add_test(test_scene_catalog test_scene_catalog.cpp)
target_link_libraries(test_scene_catalog PRIVATE kudaku_server_loop kudaku_config)

# The BodySurface feed of the publisher (app/surface_feed.cpp) and a client's copy of it
# (client_examples/common/surface.cpp) against the core's surface (no DDS).
kudaku_add_test(test_surface_feed test_surface_feed.cpp)
target_link_libraries(test_surface_feed PRIVATE kudaku_server_loop kudaku_client_common)
target_include_directories(test_surface_feed PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)

# kudaku-trace's --tool-move (tools/kudaku_trace.cpp), run as a user runs it.
kudaku_add_test(test_trace_cli test_trace_cli.cpp)
target_compile_definitions(test_trace_cli PRIVATE
  KUDAKU_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  KUDAKU_TRACE_BIN="$<TARGET_FILE:kudaku-trace>")
add_dependencies(test_trace_cli kudaku-trace)
