# kudaku_mcap: what kudaku's MCAP writer (kudaku-record) and readers (kudaku-replay,
# kudaku-sim --verify, tests) share of the format (https://mcap.dev/spec): the format's
# constants, chunk compression (zstd, lz4; Debian libzstd-dev, liblz4-dev) and the streaming
# reader. No DDS: the offline runner reads recordings without a participant.
# Headers are included as "mcap/<name>.hpp".
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET GLOBAL libzstd)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET GLOBAL liblz4)
add_library(kudaku_mcap STATIC compression.cpp format.cpp reader.cpp)
target_include_directories(kudaku_mcap PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kudaku_mcap PRIVATE PkgConfig::ZSTD PkgConfig::LZ4)
target_compile_features(kudaku_mcap PUBLIC cxx_std_20)
