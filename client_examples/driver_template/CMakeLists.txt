# A kudaku device driver in its own repository: copy this directory, replace SimulatedDevice in
# driver.cpp with your device's SDK, and build it against an installed kudaku (the kudaku-dev
# package, or `cmake --install` of a kudaku build into a prefix):
#
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=/path/to/prefix   # not needed for /usr or /usr/local
#   cmake --build build
#   build/kudaku-driver-template --domain 0 --duration 5
#
# docs/deploy.md, "Writing a device driver against the installed package".
cmake_minimum_required(VERSION 3.16)
project(kudaku_driver_template LANGUAGES C CXX)

# kudaku::client brings kudaku::dds and kudaku::idl (and Cyclone DDS) with it.
find_package(kudaku 0.1 REQUIRED)
message(STATUS "kudaku ${kudaku_VERSION} from ${kudaku_DIR}")
find_package(Threads REQUIRED)

add_executable(kudaku-driver-template driver.cpp)
target_link_libraries(kudaku-driver-template PRIVATE kudaku::client kudaku::dds kudaku::idl
                      Threads::Threads)
target_compile_features(kudaku-driver-template PRIVATE cxx_std_20)
