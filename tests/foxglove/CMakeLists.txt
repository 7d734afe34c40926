# tests/foxglove: the derived scene channels' library (client_examples/foxglove): the CDR of the
# Foxglove messages and the builder from native samples. No DDS traffic (samples are serialised
# in the test with Cyclone's stream functions). Foxglove's own decoder and definitions check the
# same messages in tests/recording and tests/bridge.
add_executable(test_foxglove test_messages.cpp test_scene_builder.cpp)
target_link_libraries(test_foxglove PRIVATE kudaku_foxglove kudaku_dds GTest::gtest_main)
target_include_directories(test_foxglove PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
gtest_discover_tests(test_foxglove DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
