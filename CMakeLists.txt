cmake_minimum_required(VERSION 3.25)
project(kudaku VERSION 0.1.0 LANGUAGES C CXX)

# One build for everything. Optional parts are switched by the options below and by
# whether their packages are present.
option(KUDAKU_BUILD_TESTS "Build the GoogleTest suite" ON)
option(KUDAKU_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(KUDAKU_BUILD_CLIENTS "Build the client programs in client_examples/" ON)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
# RelWithDebInfo defaults to -O2 -g -DNDEBUG; keep asserts out of the tick but keep symbols.
# Its debug information is level 1 (functions and line tables, no local variables or types):
# enough for perf, callgrind, heaptrack and backtraces, with objects a quarter the size and about
# a fifth less compile time (tests/core/test_world.cpp: 9.5-11.1 s of CPU with -g, 7.6-8.4 s with
# -g1). The code generated is the same (GCC's debug level does not change it).
# -DKUDAKU_FULL_DEBUG_INFO=ON keeps -g for a debugger session.
option(KUDAKU_FULL_DEBUG_INFO "RelWithDebInfo with full debug information (-g) instead of -g1" OFF)
if(NOT KUDAKU_FULL_DEBUG_INFO)
  add_compile_options($<$<CONFIG:RelWithDebInfo>:-g1>)
endif()

# Determinism: no fused multiply-add contraction, never fast-math (docs/model.md, "Determinism").
add_compile_options(-Wall -Wextra -ffp-contract=off -fno-fast-math)

# Sanitizer and fuzzing builds (CMakePresets.json, scripts/check.sh).
include(cmake/KudakuSanitizers.cmake)

# The version the programs report (SceneInfo.server_version, kudaku-sim --verify): the project
# version and, in a git checkout, the commit at configure time, since the floating-point results
# of two builds of different sources may differ.
execute_process(COMMAND git rev-parse --short=12 HEAD WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                OUTPUT_VARIABLE KUDAKU_GIT_COMMIT OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET RESULT_VARIABLE kudaku_git_result)
if(kudaku_git_result EQUAL 0 AND KUDAKU_GIT_COMMIT)
  set(KUDAKU_VERSION_STRING "${PROJECT_VERSION}+${KUDAKU_GIT_COMMIT}")
else()
  set(KUDAKU_VERSION_STRING "${PROJECT_VERSION}")
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)

add_subdirectory(server/core)
add_subdirectory(server/common)
add_subdirectory(server/mcap)
add_subdirectory(server/config)
add_subdirectory(server/render)
add_subdirectory(server/app)
add_subdirectory(tools)

# Parts that are built when present (the DDS contract and adapter, the clients).
set(optional_dirs idl server/dds server/rt server/haptics)
if(KUDAKU_BUILD_CLIENTS)
  list(APPEND optional_dirs client_examples)
endif()
foreach(dir ${optional_dirs})
  if(EXISTS ${PROJECT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

# cmake --install, find_package(kudaku), pkg-config, the systemd unit and the Debian packages.
include(cmake/KudakuInstall.cmake)

if(KUDAKU_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()

# The libFuzzer targets (the asan preset; tests/fuzz/README.md).
if(KUDAKU_BUILD_FUZZERS AND EXISTS ${PROJECT_SOURCE_DIR}/tests/fuzz/CMakeLists.txt)
  add_subdirectory(tests/fuzz)
endif()

if(KUDAKU_BUILD_BENCHMARKS)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(bench)
  else()
    message(STATUS "Google Benchmark not found: benchmarks are not built")
  endif()
endif()
