// The cost of one contact list build at fixed states of a scene (docs/performance.md, "The contact
// list build without data-dependent branches"). World::set_state marks the list for a rebuild, so
// each iteration restores a state and steps once: the step's first substep rebuilds the list.
// The iterations cycle over 8 states a few ticks apart (one state again and again would let the
// branch predictor learn its branches, which a running scene never does: half the cost).
//   build/bench/bench_list_build                       # pattern (d) at tick 250
//   KUDAKU_BENCH_SCENE=config/scenes/pattern_b.yaml KUDAKU_BENCH_TICK=100 build/bench/bench_list_build
// Counters: contact_p50_us / contact_p10_us, the step's contact phase (the build and the narrow
// phase and resolution of the step's two substeps); step_p50_us, the whole step.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "config/scene_loader.hpp"
#include "core/world.hpp"

namespace {

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

void BM_ListBuild(benchmark::State& state, int states) {
  const char* scene_env = std::getenv("KUDAKU_BENCH_SCENE");
  const char* tick_env = std::getenv("KUDAKU_BENCH_TICK");
  const std::string path = scene_env ? scene_env : std::string(KUDAKU_SOURCE_DIR) + "/config/scenes/pattern_d.yaml";
  const int tick = tick_env ? std::atoi(tick_env) : 250;
  const kudaku::core::SceneDesc scene = kudaku::config::load_scene_file(path);
  kudaku::core::World world(scene);
  for (int k = 0; k < tick; ++k) world.step();
  std::vector<kudaku::core::State> saved;
  for (int s = 0; s < states; ++s) {
    saved.push_back(world.state());
    for (int k = 0; k < 7; ++k) world.step();
  }
  std::vector<double> contact, total;
  double builds = 0, candidates = 0;
  std::size_t k = 0;
  for (auto _ : state) {
    state.PauseTiming();
    world.set_state(saved[k++ % saved.size()]);
    state.ResumeTiming();
    world.step();
    contact.push_back(world.profile().contact_us);
    total.push_back(world.profile().total_us);
    builds += world.profile().contact_list_builds;
    candidates += world.profile().contact_candidates;
  }
  const double n = static_cast<double>(contact.size());
  state.counters["contact_p50_us"] = percentile(contact, 0.5);
  state.counters["contact_p10_us"] = percentile(contact, 0.1);
  state.counters["step_p50_us"] = percentile(total, 0.5);
  state.counters["builds"] = builds / n;
  state.counters["candidates"] = candidates / n;
}

}  // namespace

BENCHMARK_CAPTURE(BM_ListBuild, eight_states, 8)->Iterations(2000)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_ListBuild, one_state, 1)->Iterations(2000)->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
