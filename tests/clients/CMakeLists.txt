# tests/clients: the client programs (client_examples/). Unit tests of the tool's motions, stdin
# parser and summary statistics, and end-to-end tests of kudaku-tool against a fake server over
# loopback DDS (domain ids 200-219, fixture.hpp).

# The fake server: a library for in-process tests and a program for trying kudaku-tool by hand.
add_library(kudaku_fake_server_lib STATIC fake_server.cpp)
target_include_directories(kudaku_fake_server_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(kudaku_fake_server_lib PUBLIC kudaku_client_common kudaku_dds)
add_executable(kudaku_fake_server fake_server_main.cpp)
target_link_libraries(kudaku_fake_server PRIVATE kudaku_fake_server_lib CLI11::CLI11)

kudaku_add_test(test_clients
  test_clock.cpp
  test_motion.cpp
  test_pose_parser.cpp
  test_summary.cpp
  test_tool_e2e.cpp)
target_link_libraries(test_clients PRIVATE kudaku_tool_lib kudaku_fake_server_lib)
target_include_directories(test_clients PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
target_compile_definitions(test_clients PRIVATE
  KUDAKU_CYCLONEDDS_XML="${PROJECT_SOURCE_DIR}/config/cyclonedds.xml"
  KUDAKU_TOOL_BIN="$<TARGET_FILE:kudaku-tool>")
add_dependencies(test_clients kudaku-tool kudaku_fake_server)
