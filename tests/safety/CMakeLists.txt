# tests/safety: what the server promises the person at the device (docs/safety.md), each promise
# a test: ownership, transitions (re-anchoring and the engage ramp), the control plane, every
# field of every topic the server reads, and process faults. DDS domain ids 131..169
# (tests/support/test_domains.hpp).
kudaku_add_test(test_safety test_ownership.cpp test_transitions.cpp test_control_plane.cpp
                test_bad_input.cpp)
target_include_directories(test_safety PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
target_link_libraries(test_safety PRIVATE kudaku_server_loop)
target_compile_definitions(test_safety PRIVATE KUDAKU_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The process faults: the real binaries, one at a time (RUN_SERIAL), with device_probe as the
# device process (killable, or run in another network namespace).
add_executable(device_probe device_probe.cpp)
target_link_libraries(device_probe PRIVATE kudaku_dds kudaku_idl kudaku_rt)
kudaku_add_serial_test(test_process_faults test_process_faults.cpp)
target_include_directories(test_process_faults PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
target_link_libraries(test_process_faults PRIVATE kudaku_dds kudaku_idl kudaku_rt)
target_compile_definitions(test_process_faults PRIVATE
  KUDAKU_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  KUDAKU_SERVER_BIN="$<TARGET_FILE:kudaku-server>"
  KUDAKU_RECORD_BIN="$<TARGET_FILE:kudaku-record>"
  KUDAKU_REPLAY_BIN="$<TARGET_FILE:kudaku-replay>"
  KUDAKU_DEVICE_PROBE_BIN="$<TARGET_FILE:device_probe>")
add_dependencies(test_process_faults kudaku-server kudaku-record kudaku-replay device_probe)

# The driver template (client_examples/driver_template/driver.cpp) is installed as source and
# built against the kudaku-dev package by tests/install; built here from the same file against the
# tree's libraries, so test_security can refuse its identity too.
find_package(Threads REQUIRED)
add_executable(driver_template_in_tree ${PROJECT_SOURCE_DIR}/client_examples/driver_template/driver.cpp)
target_link_libraries(driver_template_in_tree PRIVATE kudaku_client_common kudaku_dds kudaku_idl
                      Threads::Threads)
target_compile_features(driver_template_in_tree PRIVATE cxx_std_20)

# DDS Security with identities made by scripts/security/make-identities.sh (openssl).
find_program(KUDAKU_XVFB_FOR_SECURITY Xvfb)
kudaku_add_serial_test(test_security test_security.cpp)
target_include_directories(test_security PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
target_link_libraries(test_security PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(test_security PRIVATE
  KUDAKU_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  KUDAKU_SERVER_BIN="$<TARGET_FILE:kudaku-server>"
  KUDAKU_RECORD_BIN="$<TARGET_FILE:kudaku-record>"
  KUDAKU_TOOL_BIN="$<TARGET_FILE:kudaku-tool>"
  KUDAKU_LATENCY_BIN="$<TARGET_FILE:kudaku-latency>"
  KUDAKU_VIEW_BIN="$<TARGET_FILE:kudaku-view>"
  KUDAKU_DEVICE_PROBE_BIN="$<TARGET_FILE:device_probe>"
  KUDAKU_REPLAY_BIN="$<TARGET_FILE:kudaku-replay>"
  KUDAKU_BRIDGE_BIN="$<TARGET_FILE:kudaku-bridge>"
  KUDAKU_SNAPSHOT_BIN="$<TARGET_FILE:kudaku-snapshot>"
  KUDAKU_DRIVER_TEMPLATE_BIN="$<TARGET_FILE:driver_template_in_tree>"
  KUDAKU_SIM_BIN="$<TARGET_FILE:kudaku-sim>"
  KUDAKU_SCENE_PNG_BIN="$<TARGET_FILE:kudaku-scene-png>"
  KUDAKU_INSTALL_CMAKE="${PROJECT_SOURCE_DIR}/cmake/KudakuInstall.cmake"
  KUDAKU_XVFB="${KUDAKU_XVFB_FOR_SECURITY}")
add_dependencies(test_security kudaku-server kudaku-record kudaku-tool kudaku-latency kudaku-view
                 kudaku-replay kudaku-bridge kudaku-snapshot device_probe driver_template_in_tree
                 kudaku-sim kudaku-scene-png)
