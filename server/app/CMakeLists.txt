# kudaku_world_snapshot: core::State <-> kudaku_WorldSnapshot (the server writes it; verify and
# kudaku-sim read it).
add_library(kudaku_world_snapshot STATIC world_snapshot.cpp)
target_include_directories(kudaku_world_snapshot PUBLIC ${PROJECT_SOURCE_DIR}/server)
target_link_libraries(kudaku_world_snapshot PUBLIC kudaku_core kudaku_common kudaku_dds)

# kudaku_verify: re-simulation of a recorded session against its recorded state hashes
# (kudaku-sim --verify). Reads MCAP (kudaku_mcap) and decodes CDR with Cyclone's stream functions
# (kudaku_dds), without a DDS participant.
add_library(kudaku_verify STATIC verify.cpp)
target_include_directories(kudaku_verify PUBLIC ${PROJECT_SOURCE_DIR}/server)
target_link_libraries(kudaku_verify PUBLIC kudaku_core kudaku_common kudaku_config kudaku_mcap
                      kudaku_dds kudaku_world_snapshot)
target_compile_definitions(kudaku_verify PRIVATE KUDAKU_VERSION="${KUDAKU_VERSION_STRING}")

# kudaku-sim: the offline runner.
add_executable(kudaku-sim kudaku_sim.cpp)
target_link_libraries(kudaku-sim PRIVATE kudaku_core kudaku_common kudaku_config kudaku_render_world
                      kudaku_verify CLI11::CLI11 nlohmann_json::nlohmann_json)

# kudaku-server: the live real-time server. The loop object is a library so tests can drive it
# tick by tick without the clock.
find_package(spdlog REQUIRED)
# server_loop.cpp: the tick's steps; server_publisher.cpp: the publisher thread; server_outputs.cpp:
# the output thread (writes the tick's ToolFeedback and SimStatus);
# control_plane.cpp: SimControlRequest and scene loading; scene_catalog.cpp: what LOAD_SCENE may
# load; scene_loading.cpp: a scene ready to swap in; command_intake.cpp: ToolCommand's reader;
# surface_feed.cpp: the BodySurface changes the publisher writes.
add_library(kudaku_server_loop STATIC server_loop.cpp server_publisher.cpp server_outputs.cpp control_plane.cpp
            scene_catalog.cpp scene_loading.cpp command_intake.cpp surface_feed.cpp)
target_compile_definitions(kudaku_server_loop PRIVATE KUDAKU_VERSION="${KUDAKU_VERSION_STRING}")
target_include_directories(kudaku_server_loop PUBLIC ${PROJECT_SOURCE_DIR}/server)
target_link_libraries(kudaku_server_loop PUBLIC kudaku_core kudaku_common kudaku_config kudaku_dds
                      kudaku_world_snapshot kudaku_haptics kudaku_rt spdlog::spdlog PRIVATE yaml-cpp)
add_executable(kudaku-server kudaku_server.cpp)
target_link_libraries(kudaku-server PRIVATE kudaku_server_loop CLI11::CLI11)
