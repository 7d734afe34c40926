# kudaku-snapshot: headless PNG snapshots of a running server (docs/viewer.md, "Headless
# snapshots"). The DDS-side model is the viewer's ViewerModel, compiled in here (the viewer's
# library exists only when GLFW/OpenGL are found); the drawing is kudaku_render (cairo), which
# does not link the physics core.
add_library(kudaku_snapshot_lib STATIC collector.cpp ${PROJECT_SOURCE_DIR}/client_examples/viewer/viewer_model.cpp)
# Headers as "snapshot/<name>.hpp" and "viewer/<name>.hpp".
target_include_directories(kudaku_snapshot_lib PUBLIC ${PROJECT_SOURCE_DIR}/client_examples)
target_link_libraries(kudaku_snapshot_lib PUBLIC kudaku_dds kudaku_idl kudaku_client_common)
target_compile_features(kudaku_snapshot_lib PUBLIC cxx_std_20)

add_executable(kudaku-snapshot main.cpp)
target_link_libraries(kudaku-snapshot PRIVATE kudaku_snapshot_lib kudaku_render kudaku_client_common
                      CLI11::CLI11)
