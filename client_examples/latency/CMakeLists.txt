# kudaku-latency: a 1 kHz haptic device against a running kudaku-server that measures
# pose-to-force latency, feedback jitter and loss, and the server's own loop figures, in a free
# or a phase-locked mode (docs/latency.md). The measuring parts are a library so tests/latency
# can test the feedback bookkeeping without the program.
add_library(kudaku_latency_lib STATIC
  charts.cpp
  feedback_tracker.cpp
  latency_client.cpp
  report.cpp)
# Headers as "latency/<name>.hpp".
target_include_directories(kudaku_latency_lib PUBLIC ${PROJECT_SOURCE_DIR}/client_examples)
find_package(Threads REQUIRED)
target_link_libraries(kudaku_latency_lib PUBLIC kudaku_client_common kudaku_dds kudaku_idl
                      nlohmann_json::nlohmann_json Threads::Threads
                      PRIVATE kudaku_chart spdlog::spdlog)

add_executable(kudaku-latency main.cpp)
target_link_libraries(kudaku-latency PRIVATE kudaku_latency_lib kudaku_client_common
                      CLI11::CLI11 spdlog::spdlog)
