# tests/replay: the MCAP reader of kudaku_client_common against the recorder's writer, and
# kudaku-replay (client_examples/replay) end to end over loopback DDS (domain ids
# 230 and 231, the two free ones below config/cyclonedds.xml's limit of 231): known samples
# recorded by kudaku-record, replayed by kudaku-replay while a second kudaku-record records, and
# the two files compared with kudaku_client_common's MCAP reader. RUN_SERIAL: the tests share the
# two domain ids (each test's processes also share a discovery tag of their own).
add_executable(test_replay test_mcap_reader.cpp test_replay_e2e.cpp)
target_link_libraries(test_replay PRIVATE kudaku_client_common kudaku_recorder_lib kudaku_dds GTest::gtest_main)
target_compile_definitions(test_replay PRIVATE
  KUDAKU_RECORD_BIN="$<TARGET_FILE:kudaku-record>"
  KUDAKU_REPLAY_BIN="$<TARGET_FILE:kudaku-replay>"
  KUDAKU_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
add_dependencies(test_replay kudaku-record kudaku-replay)
gtest_discover_tests(test_replay DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE)
