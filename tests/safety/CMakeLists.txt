# tests/safety: what the server promises the person at the device (docs/safety.md), each promise
# a test: ownership, transitions (re-anchoring and the engage ramp), the control plane, every
# field of every topic the server reads, and process faults. DDS domain ids 131..169
# (tests/support/test_domains.hpp).
kudaku_add_test(test_safety test_ownership.cpp test_transitions.cpp test_control_plane.cpp
                test_bad_input.cpp)
target_include_directories(test_safety PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
target_link_libraries(test_safety PRIVATE kudaku_server_loop)
target_compile_definitions(test_safety PRIVATE KUDAKU_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
