# tests/verify: kudaku-sim --verify. The CDR decoding it uses (Cyclone's stream functions, no
# participant) against samples Cyclone encoded, and end to end: a live poking session on
# loopback DDS domain 50 recorded by kudaku-record --reset verifies with no difference; copies
# with one SimStatus hash or one ToolInput pose altered fail at exactly that tick; a cut file
# verifies up to its last complete record; a recording started mid-generation without a
# WorldSnapshot is reported as not verifiable. On domain 186 a second session with a snapshot
# every 0.5 s: recordings started mid-generation verify from a snapshot, kudaku-sim
# --from-snapshot, damaged snapshots, gaps bridged. test_world_snapshot.cpp: the snapshot codec.
# RUN_SERIAL: it runs a live 1 kHz server.
if(NOT TARGET kudaku-record)
  add_test(NAME verify_not_built COMMAND sh -c
    "echo 'kudaku-record was not built (client_examples/recorder)' >&2; exit 1")
  return()
endif()
add_executable(test_verify test_cdr.cpp test_world_snapshot.cpp test_verify_e2e.cpp)
target_link_libraries(test_verify PRIVATE kudaku_verify kudaku_world_snapshot kudaku_recorder_lib kudaku_dds
                      nlohmann_json::nlohmann_json GTest::gtest_main)
target_include_directories(test_verify PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
target_compile_definitions(test_verify PRIVATE
  KUDAKU_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  KUDAKU_SERVER_BIN="$<TARGET_FILE:kudaku-server>"
  KUDAKU_RECORD_BIN="$<TARGET_FILE:kudaku-record>"
  KUDAKU_TOOL_BIN="$<TARGET_FILE:kudaku-tool>"
  KUDAKU_SIM_BIN="$<TARGET_FILE:kudaku-sim>")
add_dependencies(test_verify kudaku-server kudaku-record kudaku-tool kudaku-sim)
gtest_discover_tests(test_verify DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE)

# scripts/long_session.sh 2: two minutes of a live session with BodyState every tick, recorded
# and verified (docs/recording.md, "Long sessions"); fails unless the recording verifies
# (match) with the verifier's peak resident memory at most 200 MiB. Domain 183.
add_test(NAME LongSession.TwoMinutes
         COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/long_session.sh 2)
set_tests_properties(LongSession.TwoMinutes PROPERTIES TIMEOUT 900 RUN_SERIAL TRUE
  ENVIRONMENT "KUDAKU_BUILD_DIR=${PROJECT_BINARY_DIR};KUDAKU_DOMAIN=183;MAX_VERIFY_RSS_MIB=200;OUT=${CMAKE_CURRENT_BINARY_DIR}/long_session")
