# kudaku-sim: the offline runner.
add_executable(kudaku-sim kudaku_sim.cpp)
target_link_libraries(kudaku-sim PRIVATE kudaku_core kudaku_common kudaku_config kudaku_render_world
                      CLI11::CLI11 nlohmann_json::nlohmann_json)

# kudaku-server: the live real-time server. The loop object is a library so tests can drive it
# tick by tick without the clock.
find_package(spdlog REQUIRED)
add_library(kudaku_server_loop STATIC server_loop.cpp)
target_include_directories(kudaku_server_loop PUBLIC ${PROJECT_SOURCE_DIR}/server)
target_link_libraries(kudaku_server_loop PUBLIC kudaku_core kudaku_common kudaku_config kudaku_dds
                      kudaku_haptics kudaku_rt spdlog::spdlog)
add_executable(kudaku-server kudaku_server.cpp)
target_link_libraries(kudaku-server PRIVATE kudaku_server_loop CLI11::CLI11)
