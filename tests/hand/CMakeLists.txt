# tests/hand: the closed-loop hand model (client_examples/hand) and the promises of
# docs/haptics.md, measured in the deterministic closed loop of tools/haptic_study: no net energy
# delivered to the hand over the hard presses, free-space drag below the aim, no sustained
# oscillation with the stiff grip at the shipped couplings, the fracture drop of the demo poke.
# Every bound is a count or a physical figure of a deterministic run, never a wall-clock rate.
kudaku_add_test(test_hand test_hand_model.cpp test_closed_loop.cpp)
target_link_libraries(test_hand PRIVATE kudaku_hand kudaku_haptic_study)
