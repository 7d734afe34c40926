# kudaku_mcap: what kudaku's MCAP writer (kudaku-record) and readers (kudaku-replay,
# kudaku-sim --verify, tests) share of the format (https://mcap.dev/spec), and a small reader.
# No DDS: the offline runner reads recordings without a participant.
# Headers are included as "mcap/<name>.hpp".
add_library(kudaku_mcap STATIC format.cpp reader.cpp)
# Installed as include/kudaku/mcap/ (cmake/KudakuInstall.cmake).
target_include_directories(kudaku_mcap PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_compile_features(kudaku_mcap PUBLIC cxx_std_20)
