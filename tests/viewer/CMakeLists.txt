# tests/viewer: kudaku-view under Xvfb with software OpenGL (Mesa llvmpipe), against a real
# kudaku-server on loopback domain ids 230-231 (220-229 are tests/recording's; 231 is the last
# id config/cyclonedds.xml has ports for), and the solids against a box this test publishes on
# domain 57. The screenshots must not be blank and must show the
# spring colours. A missing Xvfb or a viewer that was not built fails the test, never skips it.
if(NOT TARGET kudaku-view)
  add_test(NAME viewer_not_built COMMAND sh -c
    "echo 'kudaku-view was not built (GLFW/OpenGL not found): install libglfw3-dev libgl-dev' >&2; exit 1")
  return()
endif()
find_program(KUDAKU_XVFB Xvfb)
if(NOT KUDAKU_XVFB)
  set(KUDAKU_XVFB "")
endif()
pkg_check_modules(VIEWER_TEST_CAIRO REQUIRED IMPORTED_TARGET cairo)
kudaku_add_test(test_viewer test_viewer_model.cpp test_viewer_screenshot.cpp
                test_viewer_solids.cpp)
# The solids test publishes a box as the server does: the core's lattice and the server's
# SurfaceFeed (kudaku_server_loop).
target_link_libraries(test_viewer PRIVATE kudaku_viewer_lib kudaku_server_loop
                      PkgConfig::VIEWER_TEST_CAIRO)
target_compile_definitions(test_viewer PRIVATE
  KUDAKU_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  KUDAKU_XVFB="${KUDAKU_XVFB}"
  KUDAKU_SERVER_BIN="$<TARGET_FILE:kudaku-server>"
  KUDAKU_VIEW_BIN="$<TARGET_FILE:kudaku-view>")
add_dependencies(test_viewer kudaku-view kudaku-server)
target_include_directories(test_viewer PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
