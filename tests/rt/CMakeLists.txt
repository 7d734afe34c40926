# tests/rt: the real-time building blocks (clock, histogram, queue, output ring, doorbell,
# scheduling helpers).
kudaku_add_test(test_rt test_periodic_clock.cpp test_histogram.cpp test_spsc_queue.cpp test_sched.cpp
                test_spsc_ring.cpp)
target_link_libraries(test_rt PRIVATE kudaku_rt)
