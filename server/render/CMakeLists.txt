# kudaku_render: headless drawing of lattice bodies into cairo images and PNG files (no DDS, no
# display). Links the physics core only for frame_from_world(), the offline runner's path.
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
add_library(kudaku_render STATIC render.cpp)
target_include_directories(kudaku_render PUBLIC ${PROJECT_SOURCE_DIR}/server)
target_link_libraries(kudaku_render PUBLIC kudaku_core PRIVATE PkgConfig::CAIRO)
target_compile_features(kudaku_render PUBLIC cxx_std_20)
# Programs that can draw (kudaku-sim --snapshot) test for this.
target_compile_definitions(kudaku_render INTERFACE KUDAKU_HAVE_RENDER=1)
