// The closed loop of docs/haptics.md without DDS or a clock: the server's tick (the scene loaded
// for a device profile as kudaku-server loads it, World::step, haptics::OutputShaper with the
// profile's clamp and force-rate limit) and the hand model (client_examples/hand) exchanging pose
// and force once per 1 ms tick, the force arriving `delay_ticks` ticks after the pose it answers
// (1: a driver phase-locked to the server; 2: a pose that misses its tick). Deterministic: the
// same setup gives the same trace, so the figures of docs/haptics.md and the tests of
// tests/haptics/test_closed_loop.cpp are counts, not wall-clock rates.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/world.hpp"
#include "hand/hand_model.hpp"
#include "hand/trace.hpp"
#include "haptics/device_profile.hpp"
#include "tool/motion.hpp"

namespace kudaku::haptics_study {

struct LoopSetup {
  std::string scene_path;                    ///< a scene with one tool body
  std::vector<std::string> scene_overrides;  ///< "materials.block.k1=900", as kudaku-sim --set
  haptics::DeviceProfile profile;            ///< its coupling is given to the tool (server rule)
  /// The grip of the hand model; nullopt: open loop, the pose is the script (kudaku-tool).
  std::optional<hand::Grip> grip;
  double device_mass_kg = 0.045;
  int delay_ticks = 1;                       ///< >= 0
  double duration_s = 0;                     ///< 0: the motion's duration (it must be finite)
  int hand_substeps = 10;
  int threads = 1;                           ///< WorldOptions::threads (>= 1)
};

struct LoopResult {
  hand::Trace trace;                         ///< one row per tick
  hand::TraceFigures figures;
  int substeps = 0;                          ///< the world's symplectic substeps per tick
  double max_step_us = 0;                    ///< largest StepProfile::total_us (timing: a report only)
  double mean_step_us = 0;
  double p50_step_us = 0, p99_step_us = 0;   ///< of StepProfile::total_us over the run (a report only)
  int step_threads = 1;                      ///< World::step_threads()
  core::Index springs = 0, yielded = 0, broken = 0, fragments = 0;  ///< non-tool bodies at the end
  core::Index tool_yielded = 0, tool_broken = 0;  ///< of the tool body at the end
  std::vector<double> kinetic_j;            ///< the world's kinetic energy after each tick
  double body_kinetic_max_j = 0;             ///< largest kinetic energy of the world over the run
  bool finite = true;                        ///< the world stayed finite
};

/// Runs the loop; `motion` is the hand's aim (the reference), sampled at every tick's end.
/// Throws config::ConfigError for a bad scene, std::invalid_argument for a bad setup.
LoopResult run_closed_loop(const LoopSetup& setup, const tool::Motion& motion);

}  // namespace kudaku::haptics_study
