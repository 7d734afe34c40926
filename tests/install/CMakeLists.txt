# tests/install: cmake --install of this build into a temporary prefix, the driver template built
# against it with find_package(kudaku) and run against the installed server, pkg-config, the
# systemd unit (systemd-analyze verify), the LAN configuration; and test_package: the Debian
# packages built with CPack, installed, run and purged (as root only; skipped otherwise).
# Loopback DDS domains 10-19.
set(install_test_defs
  KUDAKU_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  KUDAKU_BINARY_DIR="${PROJECT_BINARY_DIR}"
  KUDAKU_TEST_WORK_DIR="${CMAKE_CURRENT_BINARY_DIR}"
  KUDAKU_CMAKE_COMMAND="${CMAKE_COMMAND}"
  KUDAKU_CPACK_COMMAND="${CMAKE_CPACK_COMMAND}"
  KUDAKU_MAKE_PROGRAM="${CMAKE_MAKE_PROGRAM}"
  KUDAKU_CXX_COMPILER="${CMAKE_CXX_COMPILER}"
  KUDAKU_CXX_LAUNCHER="${CMAKE_CXX_COMPILER_LAUNCHER}"
  KUDAKU_INSTALL_LIBDIR="${CMAKE_INSTALL_LIBDIR}")

# One ctest test for the whole program: its cases share one install (SetUpTestSuite), which
# each discovered test would repeat.
add_executable(test_install test_install.cpp)
target_link_libraries(test_install PRIVATE GTest::gtest_main)
add_test(NAME Install.TheInstalledTree COMMAND test_install)
set_tests_properties(Install.TheInstalledTree PROPERTIES TIMEOUT 900)
target_include_directories(test_install PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_install PRIVATE kudaku_client_common kudaku_dds)
target_compile_definitions(test_install PRIVATE ${install_test_defs})

# Alone (RUN_SERIAL): it installs and purges system packages.
kudaku_add_serial_test(test_package test_package.cpp)
target_include_directories(test_package PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_compile_definitions(test_package PRIVATE ${install_test_defs})

# The path rules of server/common/install_dirs (no install, no DDS).
kudaku_add_test(test_install_dirs test_install_dirs.cpp)
target_link_libraries(test_install_dirs PRIVATE kudaku_common)
target_compile_definitions(test_install_dirs PRIVATE KUDAKU_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           KUDAKU_SERVER_BIN="$<TARGET_FILE:kudaku-server>")
