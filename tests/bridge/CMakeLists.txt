# tests/bridge: kudaku-bridge (client_examples/bridge). The protocol pieces without a network,
# and end to end over loopback DDS (domain ids 171-173) with clients written with Foxglove's
# own libraries under node (@foxglove/ws-protocol over `ws`, Foxglove's OMG IDL decoder and
# published schemas; installed with npm into the build tree on first use, or the tests fail).
# RUN_SERIAL: each runs a live 1 kHz server, and they share the npm install directory.
find_program(KUDAKU_NODE node REQUIRED)
find_program(KUDAKU_NPM npm REQUIRED)

add_executable(test_bridge test_ws_protocol.cpp test_bridge_e2e.cpp)
target_link_libraries(test_bridge PRIVATE kudaku_bridge_lib nlohmann_json::nlohmann_json
                      GTest::gtest_main)
target_include_directories(test_bridge PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
target_compile_definitions(test_bridge PRIVATE
  KUDAKU_BRIDGE_BIN="$<TARGET_FILE:kudaku-bridge>"
  KUDAKU_SERVER_BIN="$<TARGET_FILE:kudaku-server>"
  KUDAKU_TOOL_BIN="$<TARGET_FILE:kudaku-tool>"
  KUDAKU_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  KUDAKU_NODE="${KUDAKU_NODE}"
  KUDAKU_NPM="${KUDAKU_NPM}"
  KUDAKU_CHECK_BRIDGE_JS="${CMAKE_CURRENT_SOURCE_DIR}/check_bridge.cjs"
  KUDAKU_NODE_PREFIX="${CMAKE_CURRENT_BINARY_DIR}/node"
  KUDAKU_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
add_dependencies(test_bridge kudaku-bridge kudaku-server kudaku-tool)
gtest_discover_tests(test_bridge DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE)
