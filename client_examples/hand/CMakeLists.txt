# kudaku_hand: the closed-loop hand and device model, its trace (CSV) and charts (PNG);
# used by kudaku-tool --hand and by tools/haptics (docs/haptics.md).
add_library(kudaku_hand STATIC hand_model.cpp trace.cpp)
target_include_directories(kudaku_hand PUBLIC ${PROJECT_SOURCE_DIR}/client_examples)  # "hand/..."
target_link_libraries(kudaku_hand PUBLIC kudaku_client_common PRIVATE kudaku_chart)
