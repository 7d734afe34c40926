# kudaku-replay: republishes an MCAP recording of kudaku-record with its original timing
# (docs/recording.md, "Replay"). Reads the file with kudaku_client_common's MCAP reader and writes
# the recorded CDR bytes unchanged (Cyclone serdata, dds_writecdr).
add_executable(kudaku-replay main.cpp replayer.cpp)
target_include_directories(kudaku-replay PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(kudaku-replay PRIVATE kudaku_client_common kudaku_recorder_lib kudaku_dds
                      kudaku_idl CLI11::CLI11)
