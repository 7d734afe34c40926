kudaku_add_test(test_config test_scene_loader.cpp)
target_link_libraries(test_config PRIVATE kudaku_config yaml-cpp)
