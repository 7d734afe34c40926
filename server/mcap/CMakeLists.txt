# kudaku_mcap: what kudaku's MCAP writer (kudaku-record) and readers (kudaku-replay,
# kudaku-sim --verify, tests) share of the format (https://mcap.dev/spec): the format's
# constants, chunk compression (zstd, lz4; Debian libzstd-dev, liblz4-dev) and the streaming
# reader. No DDS: the offline runner reads recordings without a participant.
# Headers are included as "mcap/<name>.hpp".
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET GLOBAL libzstd)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET GLOBAL liblz4)
add_library(kudaku_mcap STATIC compression.cpp format.cpp reader.cpp)
# Installed as include/kudaku/mcap/ (cmake/KudakuInstall.cmake). A static library: its users link
# zstd and lz4 too (the installed package names them; the -dev package depends on them).
target_include_directories(kudaku_mcap PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(kudaku_mcap PRIVATE $<BUILD_INTERFACE:PkgConfig::ZSTD> $<BUILD_INTERFACE:PkgConfig::LZ4>
                                          $<INSTALL_INTERFACE:zstd> $<INSTALL_INTERFACE:lz4>)
target_compile_features(kudaku_mcap PUBLIC cxx_std_20)
