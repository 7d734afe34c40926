# tests/latency: kudaku-latency (client_examples/latency) and the device's phase lock
# (kudaku_client/phase_lock.hpp). Unit tests of the tick-grid estimator, the adaptive lead and the
# phase lock on simulated clocks and delays, and of the feedback bookkeeping on synthetic
# streams; an end-to-end run of the real kudaku-server with kudaku-latency in both modes over
# config/cyclonedds.xml.
# DDS domain ids 40-49 only.
kudaku_add_test(test_latency test_tick_grid.cpp test_lead_controller.cpp test_phase_lock.cpp
  test_feedback_tracker.cpp)
target_link_libraries(test_latency PRIVATE kudaku_latency_lib)

# Starts the server: serial, so the other tests' load does not decide what it sees.
kudaku_add_serial_test(test_latency_e2e test_latency_e2e.cpp)
target_include_directories(test_latency_e2e PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
target_link_libraries(test_latency_e2e PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(test_latency_e2e PRIVATE
  KUDAKU_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  KUDAKU_SERVER_BIN="$<TARGET_FILE:kudaku-server>"
  KUDAKU_LATENCY_BIN="$<TARGET_FILE:kudaku-latency>")
add_dependencies(test_latency_e2e kudaku-server kudaku-latency)
