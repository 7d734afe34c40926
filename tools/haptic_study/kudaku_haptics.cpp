// kudaku-haptics: the closed-loop measurements of docs/haptics.md, in one process and
// deterministic (tools/haptic_study/closed_loop.hpp): a hand model holding a device, the server's
// tick, force and pose exchanged once per 1 ms tick.
//
//   kudaku-haptics run --scene S --motion poke|press|sweep ... [--csv F] [--plot PREFIX]
//   kudaku-haptics study --out DIR     every figure of docs/haptics.md (CSV, PNG, summary.md)
#include <CLI/CLI.hpp>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "haptic_study/closed_loop.hpp"
#include "haptic_study/study.hpp"

namespace {

using namespace kudaku;
using Arr3 = std::array<double, 3>;
client::Vec3 vec(const Arr3& a) { return {a[0], a[1], a[2]}; }

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "kudaku-haptics: closed-loop haptic rendering measured offline (docs/haptics.md). A hand\n"
      "model (a spring-damper grip on the device's effective mass) holds the device; the server's\n"
      "tick (the scene loaded for the device profile, the world step, the output shaper) and the\n"
      "device exchange pose and force once per 1 ms tick with --delay ticks of latency.\n"
      "Deterministic: the same options give the same numbers on any machine.",
      "kudaku-haptics"};
  app.require_subcommand(1, 1);

  haptics_study::RunOptions ro;
  Arr3 start{0.0021, -0.0013, 0.07}, target{0.0021, -0.0013, 0.049};
  CLI::App* run = app.add_subcommand("run", "one run: print its figures, optionally CSV and PNG");
  run->add_option("--scene", ro.scene, "scene file")->capture_default_str();
  run->add_option("--set", ro.overrides, "scene override PATH=VALUE (repeatable)");
  run->add_option("--profile", ro.profile, "device profile: touch, omni, falcon, omega")->capture_default_str();
  run->add_option("--grip", ro.grip, "relaxed, stiff, or open (no hand: the pose is the script)")
      ->check(CLI::IsMember({"relaxed", "stiff", "open"}))
      ->capture_default_str();
  run->add_option("--coupling-stiffness", ro.coupling_stiffness, "override the profile's [N/m]");
  run->add_option("--coupling-damping", ro.coupling_damping, "override the profile's [N s/m]");
  run->add_option("--delay", ro.delay_ticks, "ticks from pose to rendered force")->capture_default_str();
  run->add_option("--motion", ro.motion, "poke, press or sweep")
      ->check(CLI::IsMember({"poke", "press", "sweep"}))
      ->capture_default_str();
  run->add_option("--start", start, "start (poke, press) or one end (sweep) x y z [m]")->capture_default_str();
  run->add_option("--target", target, "target (poke, press) or the other end (sweep) x y z [m]")
      ->capture_default_str();
  run->add_option("--depth", ro.depth_m, "depth past the target [m]")->capture_default_str();
  run->add_option("--speed", ro.speed_m_per_s, "speed [m/s]")->capture_default_str();
  run->add_option("--hold", ro.hold_s, "press: time at depth; poke: dwell [s]")->capture_default_str();
  run->add_option("--duration", ro.duration_s, "run length [s]; 0: the motion's");
  run->add_option("--threads", ro.threads, "threads that step the world (WorldOptions::threads)")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  run->add_option("--csv", ro.csv, "write the trace as CSV");
  run->add_option("--plot", ro.plot_prefix,
                  "write PREFIX-time.png and PREFIX-force-depth.png (a sweep: PREFIX-slide.png too)");
  run->add_option("--cycles", ro.cycles, "sweep: there-and-back cycles")->check(CLI::Range(1, 1000))->capture_default_str();

  std::string out_dir = "build/haptics";
  bool quick = false;
  CLI::App* study = app.add_subcommand("study", "every measurement of docs/haptics.md");
  study->add_option("--out", out_dir, "output directory (CSV, PNG, summary.md)")->capture_default_str();
  study->add_flag("--quick", quick, "shorter runs (the 30 s press becomes 5 s): for a smoke test");
  study->add_option("--source", ro.source_dir, "the source tree (config/scenes)")->capture_default_str();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 1;
  }
  try {
    if (run->parsed()) {
      ro.start = vec(start);
      ro.target = vec(target);
      const haptics_study::LoopResult r = haptics_study::run_once(ro);
      std::cout << haptics_study::describe(r) << "\n";
      return 0;
    }
    ro.quick = quick;
    return haptics_study::run_study(ro, out_dir, std::cout) ? 0 : 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kudaku-haptics: %s\n", e.what());
    return 2;
  }
}
