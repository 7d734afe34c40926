# tests/hand: the closed-loop hand model (client_examples/hand) and the promises of
# docs/haptics.md, measured in the deterministic closed loop of tools/haptic_study: no net energy
# delivered to the hand over the hard presses, free-space drag below the aim, no sustained
# oscillation with the stiff grip at the shipped couplings, the fracture drop of the demo poke.
# Every bound is a count or a physical figure of a deterministic run, never a wall-clock rate.
kudaku_add_test(test_hand test_hand_model.cpp test_closed_loop.cpp)
target_link_libraries(test_hand PRIVATE kudaku_hand kudaku_haptic_study)

# kudaku-tool --hand against the real kudaku-server: the device cycle locks to the server's ticks
# (counted, not timed). Starts the server: serial. Domain ids 192 and 193.
kudaku_add_serial_test(test_hand_lock_e2e test_hand_lock_e2e.cpp)
target_include_directories(test_hand_lock_e2e PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
target_link_libraries(test_hand_lock_e2e PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(test_hand_lock_e2e PRIVATE
  KUDAKU_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  KUDAKU_SERVER_BIN="$<TARGET_FILE:kudaku-server>"
  KUDAKU_TOOL_BIN="$<TARGET_FILE:kudaku-tool>")
add_dependencies(test_hand_lock_e2e kudaku-server kudaku-tool)
