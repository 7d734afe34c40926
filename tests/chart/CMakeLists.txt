kudaku_add_test(test_chart test_chart.cpp)
target_link_libraries(test_chart PRIVATE kudaku_chart)
