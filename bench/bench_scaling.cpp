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
// and a third (BM_Press): a firm block (the demo block's material, made unable to yield) held by
// its bottom layer, pressed 6 mm deep in the middle of its top face by the demo's capsule tool,
// which then slides along it at 5 mm/s in the window; with the tool contact's broad phase and
// without it (a scan of every surface triangle each substep), to report the cost per tool contact.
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
//   build/bench/bench_scaling --benchmark_filter='BM_Press'    # the pressed block only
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

// ---- The pressed block (BM_Press) ------------------------------------------------------------
struct PressSize {
  int nx, ny, nz;
};
constexpr std::array<PressSize, 2> kPressSizes{{{6, 6, 4}, {25, 25, 16}}};  // the demo's block, 10,000
constexpr int kPressSteps = 900;  // down 2 mm to the face and 6 mm in at 1 cm/s, then 100 held

kudaku::core::SceneDesc press_scene(const PressSize& size) {
  kudaku::core::SceneDesc s;
  s.name = "press";
  s.contact.tool_stiffness_n_per_m = 2000;
  kudaku::core::BodyDesc block;
  block.name = "block";
  block.material = kudaku::core::Material{1e-3, 400, 8, 0.1, 1.5, 2.0};
  block.material.friction_static = 0.5;
  block.material.friction_dynamic = 0.4;
  block.shape = kudaku::core::Shape::box_by_masses(size.nx, size.ny, size.nz);
  block.drive_handle_fraction = 1.0 / size.nz;  // the bottom layer, held
  s.bodies.push_back(block);
  kudaku::core::BodyDesc tool;
  tool.name = "tool";
  tool.material = kudaku::core::Material{3e-4, 3000, 300, 0.1, 1.5, 2.0};
  tool.shape = kudaku::core::Shape::capsule(0.01, 0.04);
  tool.tool.enabled = true;
  tool.tool.stiffness_n_per_m = 300;
  tool.tool.damping_ns_per_m = 1.0;
  tool.tool.handle_fraction = 0.3;
  s.bodies.push_back(tool);
  // The block on the floor (its lowest masses at 0); the tool over the middle of its top face,
  // the capsule's lowest mass 2 mm above it.
  kudaku::core::World probe(s);
  const kudaku::core::BodyStats b = probe.body_stats(0), t = probe.body_stats(1);
  s.bodies[0].position_m.z() -= b.bounds_min_m.z();
  const double top = b.bounds_max_m.z() - b.bounds_min_m.z();
  const Vec3 mid = 0.5 * (b.bounds_min_m + b.bounds_max_m);
  const double below = probe.state().tool_target_position_m[0].z() - t.bounds_min_m.z();
  s.bodies[1].position_m = Vec3(mid.x() + 0.0021, mid.y() - 0.0013, top + 0.002 + below);
  return s;
}

void BM_Press(benchmark::State& state) {
  const PressSize& size = kPressSizes[static_cast<std::size_t>(state.range(0))];
  kudaku::core::WorldOptions options;
  options.threads = static_cast<int>(state.range(1));
  options.tool_broad_phase = state.range(2) != 0;
  const kudaku::core::SceneDesc scene = press_scene(size);
  kudaku::core::World w(scene, options);
  const Vec3 start = w.state().tool_target_position_m[0];
  int tick = 0;
  auto target = [&](int k) {
    const double t = k * scene.dt_s;
    Vec3 p = start;
    p.z() -= std::min(0.008, 0.01 * t);
    if (k >= kPressSteps) p.x() += 0.005 * (t - kPressSteps * scene.dt_s);
    return p;
  };
  for (; tick < kPressSteps; ++tick) {
    w.set_tool_target(0, target(tick), kudaku::core::Quat::Identity());
    w.step();
  }
  std::vector<double> total, tool_us;
  total.reserve(kSteps);
  tool_us.reserve(kSteps);
  double pressed = 0, candidates = 0, gathers = 0, force = 0;
  for (auto _ : state) {
    w.set_tool_target(0, target(tick++), kudaku::core::Quat::Identity());
    w.step();
    const kudaku::core::StepProfile& p = w.profile();
    total.push_back(p.total_us);
    tool_us.push_back(p.tool_contact_us);
    pressed += p.tool_surface_contacts;
    candidates += p.tool_contact_candidates;
    gathers += p.tool_contact_gathers;
    force += w.tool_wrench(0).force_n.z();
  }
  const double n = static_cast<double>(total.size());
  const double substeps = w.model().substeps;
  double tool_sum = 0;
  for (const double u : tool_us) tool_sum += u;
  state.counters["masses"] = w.model().mass_count();
  state.counters["threads"] = w.step_threads();
  state.counters["substeps"] = substeps;
  state.counters["force_n"] = force / n;
  state.counters["surface_tris"] = static_cast<double>(w.surface().size());
  state.counters["pressed"] = pressed / (n * substeps);      // triangles pressed, a substep
  state.counters["looked_at"] = candidates / (n * substeps);  // triangles the broad phase gave
  state.counters["gathers"] = gathers / n;                    // a step
  state.counters["tool_us"] = tool_sum / n;
  state.counters["tool_p99_us"] = percentile(tool_us, 0.99);
  state.counters["ns_per_contact"] = pressed > 0 ? 1000.0 * tool_sum / pressed : 0.0;
  state.counters["p50_us"] = percentile(total, 0.50);
  state.counters["p99_us"] = percentile(total, 0.99);
  state.counters["max_us"] = *std::max_element(total.begin(), total.end());
  state.counters["broken"] = w.body_stats(0).broken;
  state.SetLabel(options.tool_broad_phase ? "broad phase" : "scan");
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

// Arguments: block (0: the demo's 6 x 6 x 4, 1: 25 x 25 x 16 = 10,000 masses), threads, broad
// phase (1) or scan (0).
BENCHMARK(BM_Press)
    ->Args({0, 1, 1})
    ->Args({0, 1, 0})
    ->Args({1, 1, 1})
    ->Args({1, 2, 1})
    ->Args({1, 2, 0})
    ->ArgNames({"block", "threads", "broad"})
    ->Iterations(kSteps)
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();

BENCHMARK_MAIN();
