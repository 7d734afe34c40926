// Step time of the shipped scenes on one thread (Google Benchmark). Each iteration is one step;
// when a scene's duration is reached the world is rebuilt outside the timed region, so the
// numbers average over the whole scene (approach, impact and aftermath).
#include <benchmark/benchmark.h>

#include <memory>
#include <string>

#include "config/scene_loader.hpp"
#include "core/world.hpp"

namespace {

void BM_SceneStep(benchmark::State& state, const std::string& rel) {
  const kudaku::core::SceneDesc scene =
      kudaku::config::load_scene_file(std::string(KUDAKU_SOURCE_DIR) + "/config/scenes/" + rel);
  const auto steps = static_cast<std::uint64_t>(std::llround(scene.duration_s / scene.dt_s));
  auto world = std::make_unique<kudaku::core::World>(scene);
  double cg = 0, contacts = 0;
  for (auto _ : state) {
    if (world->state().tick >= steps) {
      state.PauseTiming();
      world = std::make_unique<kudaku::core::World>(scene);
      state.ResumeTiming();
    }
    world->step();
    cg += world->profile().cg_iterations;
    contacts += world->profile().contacts;
  }
  state.counters["masses"] = world->model().mass_count();
  state.counters["cg_iterations"] = benchmark::Counter(cg, benchmark::Counter::kAvgIterations);
  state.counters["contacts"] = benchmark::Counter(contacts, benchmark::Counter::kAvgIterations);
}

BENCHMARK_CAPTURE(BM_SceneStep, drop, std::string("drop.yaml"))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_SceneStep, pattern_a, std::string("pattern_a.yaml"))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_SceneStep, pattern_b, std::string("pattern_b.yaml"))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_SceneStep, pattern_c, std::string("pattern_c.yaml"))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_SceneStep, pattern_d, std::string("pattern_d.yaml"))->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
