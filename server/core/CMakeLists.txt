# The physics core: Eigen only. No DDS, no logging, no file I/O.
add_library(kudaku_core STATIC
  classify.cpp
  lattice.cpp
  shape.cpp
  world.cpp
  worker_pool.cpp)
target_include_directories(kudaku_core PUBLIC ${PROJECT_SOURCE_DIR}/server)
target_link_libraries(kudaku_core PUBLIC Eigen3::Eigen)
target_compile_features(kudaku_core PUBLIC cxx_std_20)
# The step's worker pool (core/worker_pool.hpp): std::thread only.
find_package(Threads REQUIRED)
target_link_libraries(kudaku_core PUBLIC Threads::Threads)
