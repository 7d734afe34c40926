// Step time of the shipped scenes on one thread, and of the larger ones on two (Google Benchmark;
// WorldOptions::threads with the default threshold, so a body below it steps on one thread
// anyway). Each iteration is one step;
// when a scene's duration is reached the world is rebuilt outside the timed region, so the
// numbers average over the whole scene (approach, impact and aftermath).
#include <benchmark/benchmark.h>

#include <memory>
#include <string>

#include "config/scene_loader.hpp"
#include "core/world.hpp"

namespace {

void BM_SceneStep(benchmark::State& state, const std::string& rel, int threads = 1) {
  const kudaku::core::SceneDesc scene =
      kudaku::config::load_scene_file(std::string(KUDAKU_SOURCE_DIR) + "/config/scenes/" + rel);
  const auto steps = static_cast<std::uint64_t>(std::llround(scene.duration_s / scene.dt_s));
  kudaku::core::WorldOptions options;
  options.threads = threads;
  auto world = std::make_unique<kudaku::core::World>(scene, options);
  double cg = 0, contacts = 0;
  for (auto _ : state) {
    if (world->state().tick >= steps) {
      state.PauseTiming();
      world = std::make_unique<kudaku::core::World>(scene, options);
      state.ResumeTiming();
    }
    world->step();
    cg += world->profile().cg_iterations;
    contacts += world->profile().contacts;
  }
  state.counters["masses"] = world->model().mass_count();
  state.counters["threads"] = world->step_threads();
  state.counters["cg_iterations"] = benchmark::Counter(cg, benchmark::Counter::kAvgIterations);
  state.counters["contacts"] = benchmark::Counter(contacts, benchmark::Counter::kAvgIterations);
}

BENCHMARK_CAPTURE(BM_SceneStep, drop, std::string("drop.yaml"))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_SceneStep, pattern_a, std::string("pattern_a.yaml"))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_SceneStep, pattern_b, std::string("pattern_b.yaml"))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_SceneStep, pattern_c, std::string("pattern_c.yaml"))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_SceneStep, pattern_d, std::string("pattern_d.yaml"))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_SceneStep, pattern_c_2threads, std::string("pattern_c.yaml"), 2)
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_SceneStep, pattern_d_2threads, std::string("pattern_d.yaml"), 2)
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
