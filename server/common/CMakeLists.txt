# Helpers shared by the server and the offline tools: state hash, statistics.
add_library(kudaku_common STATIC state_hash.cpp stats.cpp)
target_include_directories(kudaku_common PUBLIC ${PROJECT_SOURCE_DIR}/server)
target_link_libraries(kudaku_common PUBLIC kudaku_core PRIVATE PkgConfig::XXHASH)
