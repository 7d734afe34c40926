# kudaku-tool: the tool client (docs/devices.md). The motions, the stdin parser, the summary and
# the run loop are a library so tests/clients can test them without the program.
add_library(kudaku_tool_lib STATIC
  motion.cpp
  pose_parser.cpp
  pose_source.cpp
  summary.cpp
  tool_client.cpp)
# Headers as "tool/<name>.hpp".
target_include_directories(kudaku_tool_lib PUBLIC ${PROJECT_SOURCE_DIR}/client_examples)
target_link_libraries(kudaku_tool_lib PUBLIC kudaku_client_common kudaku_dds kudaku_idl kudaku_hand
                      nlohmann_json::nlohmann_json PRIVATE spdlog::spdlog)
find_package(Threads REQUIRED)
target_link_libraries(kudaku_tool_lib PUBLIC Threads::Threads)

add_executable(kudaku-tool main.cpp)
target_link_libraries(kudaku-tool PRIVATE kudaku_tool_lib kudaku_client_common CLI11::CLI11
                      spdlog::spdlog)
