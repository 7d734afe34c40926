# tests/foxglove: the derived scene channels' library (client_examples/foxglove): the CDR of the
# Foxglove messages, the builder from native samples, and the pictures drawn from recorded
# derived messages (server/render/render_scene). No DDS traffic (samples are serialised in the
# test with Cyclone's stream functions). Foxglove's own decoder and definitions check the same
# messages in tests/recording and tests/bridge.
add_executable(test_foxglove test_messages.cpp test_scene_builder.cpp test_scene_picture.cpp)
target_link_libraries(test_foxglove PRIVATE kudaku_foxglove kudaku_foxglove_picture
                      kudaku_recorder_lib kudaku_dds nlohmann_json::nlohmann_json
                      GTest::gtest_main)
target_include_directories(test_foxglove PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
target_compile_definitions(test_foxglove PRIVATE KUDAKU_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp"
                           KUDAKU_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(test_foxglove DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
