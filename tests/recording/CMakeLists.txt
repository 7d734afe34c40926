# tests/recording: kudaku-record (client_examples/recorder). Unit tests of the MCAP writer and
# recovery against the specification (parsed by a small reader of the tests' own, not the
# writer's code), and end-to-end tests over loopback DDS (domain ids 220-229, and 170 for the
# derived scene channels) whose files are read by @mcap/core under node, whose live session is
# decoded message by message with Foxglove's OMG IDL decoder, and whose derived scene channels
# are checked against Foxglove's published schema package (all installed with npm into the
# build tree on first use; if that fails the tests fail).
find_program(KUDAKU_NODE node REQUIRED)
find_program(KUDAKU_NPM npm REQUIRED)

add_executable(test_recording
  test_mcap_writer.cpp
  test_tick_gaps.cpp
  test_record_e2e.cpp)
# The tests' own MCAP reader calls zstd and lz4 directly, not kudaku_mcap's wrappers.
target_link_libraries(test_recording PRIVATE kudaku_recorder_lib kudaku_dds
                      nlohmann_json::nlohmann_json GTest::gtest_main PkgConfig::ZSTD PkgConfig::LZ4)
target_include_directories(test_recording PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
target_compile_definitions(test_recording PRIVATE
  KUDAKU_RECORD_BIN="$<TARGET_FILE:kudaku-record>"
  KUDAKU_SERVER_BIN="$<TARGET_FILE:kudaku-server>"
  KUDAKU_TOOL_BIN="$<TARGET_FILE:kudaku-tool>"
  KUDAKU_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  KUDAKU_DECODE_MCAP_JS="${CMAKE_CURRENT_SOURCE_DIR}/decode_mcap.cjs"
  KUDAKU_NODE="${KUDAKU_NODE}"
  KUDAKU_NPM="${KUDAKU_NPM}"
  KUDAKU_CHECK_MCAP_JS="${CMAKE_CURRENT_SOURCE_DIR}/check_mcap.cjs"
  KUDAKU_CHECK_FOXGLOVE_JS="${CMAKE_CURRENT_SOURCE_DIR}/check_foxglove.cjs"
  KUDAKU_NODE_PREFIX="${CMAKE_CURRENT_BINARY_DIR}/node"
  KUDAKU_IDL_PATH="${PROJECT_SOURCE_DIR}/idl/kudaku.idl"
  KUDAKU_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
# A client that deserialises LoopStats (dds_take), beside kudaku-record (dds_takecdr), for the
# hostile-LoopStats test.
add_executable(typed_loopstats_reader typed_loopstats_reader.cpp)
target_link_libraries(typed_loopstats_reader PRIVATE kudaku_dds kudaku_idl)
target_compile_definitions(test_recording PRIVATE
  KUDAKU_TYPED_LOOPSTATS_READER_BIN="$<TARGET_FILE:typed_loopstats_reader>")
add_dependencies(test_recording kudaku-record kudaku-server kudaku-tool typed_loopstats_reader)
# The e2e tests share the npm install directory: RUN_SERIAL keeps two from installing at once.
gtest_discover_tests(test_recording DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE)
