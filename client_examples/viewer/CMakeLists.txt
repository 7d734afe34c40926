# kudaku-view: the live 3D viewer (docs/viewer.md). GLFW + legacy OpenGL for the scene, cairo for
# the text overlay and the --screenshot PNG. The DDS-side model and the camera are a library so
# they can be tested without a display. Like every client it does not link the physics core (so
# not kudaku_render either; the colours are repeated in main.cpp).
add_library(kudaku_viewer_lib STATIC viewer_model.cpp camera.cpp)
# Headers as "viewer/<name>.hpp".
target_include_directories(kudaku_viewer_lib PUBLIC ${PROJECT_SOURCE_DIR}/client_examples)
target_link_libraries(kudaku_viewer_lib PUBLIC kudaku_dds kudaku_idl kudaku_client_common)
target_compile_features(kudaku_viewer_lib PUBLIC cxx_std_20)

pkg_check_modules(VIEWER_CAIRO REQUIRED IMPORTED_TARGET cairo)
add_executable(kudaku-view main.cpp)
target_link_libraries(kudaku-view PRIVATE kudaku_viewer_lib kudaku_client_common glfw
                      OpenGL::GL PkgConfig::VIEWER_CAIRO)
