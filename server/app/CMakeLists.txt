# kudaku-sim: the offline runner.
add_executable(kudaku-sim kudaku_sim.cpp)
target_link_libraries(kudaku-sim PRIVATE kudaku_core kudaku_common kudaku_config CLI11::CLI11
                      nlohmann_json::nlohmann_json)
