# kudaku_rt: the real-time loop's building blocks. No DDS, no physics, no logging library:
# an absolute-deadline periodic clock, scheduling / affinity / memory locking, lock-free
# histograms and a single-producer single-consumer queue.
find_package(Threads REQUIRED)
add_library(kudaku_rt STATIC periodic_clock.cpp sched.cpp histogram.cpp)
target_include_directories(kudaku_rt PUBLIC ${PROJECT_SOURCE_DIR}/server)
target_link_libraries(kudaku_rt PUBLIC Threads::Threads)
target_compile_features(kudaku_rt PUBLIC cxx_std_20)
