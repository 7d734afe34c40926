# kudaku_render: headless drawing of lattice bodies into cairo images and PNG files (no DDS, no
# display, no physics: a Frame of plain arrays in, pixels out; render_scene: coloured
# primitives, as the derived Foxglove scene channels hold them). kudaku_render_world fills a Frame
# from the physics core's World, for the offline runner; DDS clients use kudaku_render alone.
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
add_library(kudaku_render STATIC render.cpp render_scene.cpp)
target_include_directories(kudaku_render PUBLIC ${PROJECT_SOURCE_DIR}/server)
# core/types.hpp (Eigen vectors) is header-only: no link to the core's code.
target_link_libraries(kudaku_render PUBLIC Eigen3::Eigen PRIVATE PkgConfig::CAIRO)
target_compile_features(kudaku_render PUBLIC cxx_std_20)
# Programs that can draw (kudaku-sim --snapshot) test for this.
target_compile_definitions(kudaku_render INTERFACE KUDAKU_HAVE_RENDER=1)

add_library(kudaku_render_world STATIC render_world.cpp)
target_link_libraries(kudaku_render_world PUBLIC kudaku_render kudaku_core)
