# Helpers shared by the server and the offline tools: state hash, statistics, and where an
# installed or a build-tree program finds its files.
include(GNUInstallDirs)
add_library(kudaku_common STATIC state_hash.cpp stats.cpp install_dirs.cpp)
target_include_directories(kudaku_common PUBLIC ${PROJECT_SOURCE_DIR}/server)
target_link_libraries(kudaku_common PUBLIC kudaku_core PRIVATE PkgConfig::XXHASH)
# Only install_dirs.cpp gets the paths, so a new build directory does not recompile the rest.
set_source_files_properties(install_dirs.cpp PROPERTIES COMPILE_DEFINITIONS
  "KUDAKU_INSTALL_BINDIR=\"${CMAKE_INSTALL_BINDIR}\";KUDAKU_INSTALL_DATADIR=\"${CMAKE_INSTALL_DATADIR}\";KUDAKU_SOURCE_CONFIG_DIR=\"${PROJECT_SOURCE_DIR}/config\"")
