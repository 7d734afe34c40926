# tests/snapshot: kudaku-snapshot's tick selection (Collector, no DDS) and the program end to end
# against a real kudaku-server on loopback domain 231 (shared with tests/viewer and tests/replay;
# a discovery tag of this test keeps their processes apart). RUN_SERIAL: it runs a live 1 kHz
# server, and the domain id is shared.
if(NOT TARGET kudaku-snapshot)
  add_test(NAME snapshot_not_built COMMAND sh -c
    "echo 'kudaku-snapshot was not built (client_examples/snapshot)' >&2; exit 1")
  return()
endif()
pkg_check_modules(SNAPSHOT_TEST_CAIRO REQUIRED IMPORTED_TARGET cairo)
add_executable(test_snapshot test_collector.cpp test_snapshot_e2e.cpp)
target_link_libraries(test_snapshot PRIVATE kudaku_snapshot_lib PkgConfig::SNAPSHOT_TEST_CAIRO
                      GTest::gtest_main)
target_compile_definitions(test_snapshot PRIVATE
  KUDAKU_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  KUDAKU_SERVER_BIN="$<TARGET_FILE:kudaku-server>"
  KUDAKU_SNAPSHOT_BIN="$<TARGET_FILE:kudaku-snapshot>")
add_dependencies(test_snapshot kudaku-snapshot kudaku-server)
gtest_discover_tests(test_snapshot DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE)
target_include_directories(test_snapshot PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
