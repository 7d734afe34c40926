// Step time against lattice size, on one and two threads (Google Benchmark; numbers to report,
// never pass/fail). Each benchmark runs one fixed window of 200 steps of one scene: a body of the
// given mass count dropped onto the floor, in one of two cases:
//   smash (BM_Scaling):  at 1 m/s with the paper's pattern (d) material (y_p = 1.02, b_p = 1.05):
//                        the body breaks into pieces (about half of its springs break), so the
//                        window holds the impact, floor contacts, yielding, breaking and the
//                        mass-mass contacts of a growing broken surface;
//   crack (BM_Crack):    at 0.8 m/s with the crack class scene's material (y_p = 1.04, b_p = 1.08,
//                        config/scenes/classes/crack.yaml): a few springs break where the impact
//                        concentrates and the shape is kept.
// The core's classifier names the outcome after the window (the benchmark's label, and the
// counters outcome = core::Outcome, broken_frac, largest_share). 381 masses is the drop test's
// sphere; the others are boxes of exactly nx x ny x nz masses.
//
// Counters: masses, mean CG iterations and contacts per step, the mean time of each phase of
// core::StepProfile [us], and the per-step percentiles p50 / p99 / max of StepProfile::total_us.
//
//   build/bench/bench_scaling                       # every size, 1 and 2 threads, both cases
//   build/bench/bench_scaling --benchmark_filter='size:5/'     # 10000 masses only
//   build/bench/bench_scaling --benchmark_filter='BM_Crack'    # the cracking body only
#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "core/world.hpp"

namespace {

using kudaku::core::Index;
using kudaku::core::Vec3;

struct Size {
  int masses, nx, ny, nz;  // nx = 0: the sphere of radius 0.04 m
};
constexpr std::array<Size, 7> kSizes{{{381, 0, 0, 0},
                                      {1000, 10, 10, 10},
                                      {2500, 10, 10, 25},
                                      {5000, 25, 20, 10},
                                      {7500, 25, 20, 15},
                                      {10000, 25, 20, 20},
                                      {20000, 25, 40, 20}}};
constexpr int kSteps = 200;

enum class Case { kSmash, kCrack };

kudaku::core::SceneDesc scene_for(const Size& size, Case c) {
  kudaku::core::SceneDesc s;
  s.name = "scaling";
  // KUDAKU_BENCH_SKIN: the contact list's skin ratio (it changes the cost, never the result).
  if (const char* skin = std::getenv("KUDAKU_BENCH_SKIN")) s.contact.skin_ratio = std::atof(skin);
  // KUDAKU_BENCH_BUILD_SUBSTEPS: the substeps a list build is spread over (cost only, as the skin).
  if (const char* bs = std::getenv("KUDAKU_BENCH_BUILD_SUBSTEPS")) s.contact.build_substeps = std::atoi(bs);
  // KUDAKU_BENCH_BUILD_SUBSTEPS: the substeps a list build is spread over (cost only, as the skin).
  if (const char* bs = std::getenv("KUDAKU_BENCH_BUILD_SUBSTEPS")) s.contact.build_substeps = std::atoi(bs);
  if (const char* bs = std::getenv("KUDAKU_BENCH_BUILD_SUBSTEPS")) s.contact.build_substeps = std::atoi(bs);
  kudaku::core::BodyDesc b;
  b.name = "body";
  b.material.yield_ratio = c == Case::kSmash ? 1.02 : 1.04;
  b.material.break_ratio = c == Case::kSmash ? 1.05 : 1.08;
  b.shape = size.nx == 0 ? kudaku::core::Shape::sphere(0.04)
                         : kudaku::core::Shape::box_by_masses(size.nx, size.ny, size.nz);
  s.bodies.push_back(b);
  return s;
}

// The body just above the floor (lowest mass 0.5 mm up), falling at speed_m_per_s.
void drop_onto_floor(kudaku::core::World& w, double speed_m_per_s) {
  kudaku::core::State st = w.state();
  double zmin = st.position_m[0].z();
  for (const Vec3& x : st.position_m) zmin = std::min(zmin, x.z());
  for (Vec3& x : st.position_m) x.z() += 0.0005 - zmin;
  for (Vec3& v : st.velocity_m_per_s) v = Vec3(0, 0, -speed_m_per_s);
  w.set_state(st);
}

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const auto k = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size()))) - 1;
  return v[std::min(k, v.size() - 1)];
}

void run_case(benchmark::State& state, Case c) {
  const Size& size = kSizes[static_cast<std::size_t>(state.range(0))];
  kudaku::core::WorldOptions options;
  options.threads = static_cast<int>(state.range(1));
  options.parallel_min_masses = static_cast<Index>(state.range(2));
  options.worker_spin_us = static_cast<int>(state.range(3));
  kudaku::core::World w(scene_for(size, c), options);
  drop_onto_floor(w, c == Case::kSmash ? 1.0 : 0.8);
  std::vector<double> total;
  total.reserve(kSteps);
  double forces = 0, solve = 0, integrate = 0, contact = 0, plasticity = 0, fragments = 0;
  double cg = 0, contacts = 0, floor = 0, broken = 0, builds = 0, candidates = 0, list_pairs = 0;
  for (auto _ : state) {
    w.step();
    const kudaku::core::StepProfile& p = w.profile();
    total.push_back(p.total_us);
    forces += p.forces_us;
    solve += p.solve_us;
    integrate += p.integrate_us;
    contact += p.contact_us;
    plasticity += p.plasticity_us;
    fragments += p.fragments_us;
    cg += p.cg_iterations;
    contacts += p.contacts;
    floor += p.floor_contacts;
    broken += p.springs_broken;
    builds += p.contact_list_builds;
    candidates += p.contact_candidates;
    list_pairs += p.contact_list_pairs;
  }
  const double n = static_cast<double>(total.size());
  state.counters["masses"] = w.model().mass_count();
  state.counters["threads"] = w.step_threads();
  state.counters["cg_it"] = cg / n;
  state.counters["contacts"] = contacts / n;
  state.counters["floor"] = floor / n;
  state.counters["broken"] = broken;
  state.counters["substeps"] = w.model().substeps;
  state.counters["list_builds"] = builds / n;
  state.counters["list_pairs"] = list_pairs / n;
  state.counters["forces_us"] = forces / n;
  state.counters["solve_us"] = solve / n;
  state.counters["integr_us"] = integrate / n;
  state.counters["contact_us"] = contact / n;
  state.counters["plast_us"] = plasticity / n;
  state.counters["frag_us"] = fragments / n;
  state.counters["p50_us"] = percentile(total, 0.50);
  state.counters["p99_us"] = percentile(total, 0.99);
  state.counters["max_us"] = *std::max_element(total.begin(), total.end());
  const kudaku::core::BodyStats bs = w.body_stats(0);
  state.counters["outcome"] = static_cast<double>(bs.outcome);
  state.counters["broken_frac"] = bs.broken_fraction;
  state.counters["largest_share"] = bs.largest_fragment_share;
  state.SetLabel(std::string(kudaku::core::outcome_name(bs.outcome)));
}

void BM_Scaling(benchmark::State& state) { run_case(state, Case::kSmash); }
void BM_Crack(benchmark::State& state) { run_case(state, Case::kCrack); }

// Arguments: size index, threads, WorldOptions::parallel_min_masses (0: split even the smallest
// body, to show where a second thread starts to pay), WorldOptions::worker_spin_us (the default,
// and for the two largest sizes on two threads also a spin long enough to bridge a whole step's
// one-thread parts).
void Sizes(benchmark::internal::Benchmark* b) {
  for (int i = 0; i < static_cast<int>(kSizes.size()); ++i) {
    for (int t : {1, 2}) b->Args({i, t, 0, 200});
    if (i >= static_cast<int>(kSizes.size()) - 2) b->Args({i, 2, 0, 5000});
  }
}

}  // namespace

BENCHMARK(BM_Scaling)
    ->Apply(Sizes)
    ->ArgNames({"size", "threads", "min", "spin"})
    ->Iterations(kSteps)
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();

BENCHMARK(BM_Crack)
    ->Apply(Sizes)
    ->ArgNames({"size", "threads", "min", "spin"})
    ->Iterations(kSteps)
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();

BENCHMARK_MAIN();
