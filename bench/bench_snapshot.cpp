// What a WorldSnapshot costs (docs/protocol.md, "WorldSnapshot"): the tick's copy of the whole
// state into the snapshot thread's buffer (core::copy_state_into, the only part on the tick), and
// the snapshot thread's encoding into a DDS sample and its CDR serialisation, for poke.yaml and
// for boxes of 1 000 to 100 000 masses. Counters: masses, springs, bytes (the CDR payload).
#include <benchmark/benchmark.h>

#include <dds/ddsi/ddsi_cdrstream.h>

#include <memory>
#include <string>

#include "app/world_snapshot.hpp"
#include "config/scene_loader.hpp"
#include "core/world.hpp"

namespace {

using namespace kudaku;

core::SceneDesc scene_of(int n) {  // 0: poke.yaml; else a box of about n masses
  if (n == 0)
    return config::load_scene_file(std::string(KUDAKU_SOURCE_DIR) + "/config/scenes/poke.yaml");
  core::SceneDesc s;
  core::BodyDesc b;
  b.name = "box";
  int side = 1;
  while (side * side * side < n) ++side;
  b.shape = core::Shape::box_by_masses(side, side, side);
  s.bodies.push_back(b);
  return s;
}

std::size_t cdr_bytes(const kudaku_WorldSnapshot& s) {
  dds_ostream_t os;
  dds_ostream_init(&os, 0, 1);
  dds_stream_write(&os, reinterpret_cast<const char*>(&s), kudaku_WorldSnapshot_desc.m_ops);
  const std::size_t n = os.m_index + 4;
  dds_ostream_fini(&os);
  return n;
}

void counters(benchmark::State& state, const core::World& w) {
  state.counters["masses"] = static_cast<double>(w.model().mass_count());
  state.counters["springs"] = static_cast<double>(w.model().spring_count());
  dds::Sample<kudaku_WorldSnapshot> s;
  server::encode_snapshot(w.state(), 0, 0, server::SnapshotScene{"x", "x", "", {}, 1e-3, 4}, s);
  state.counters["bytes"] = static_cast<double>(cdr_bytes(*s));
}

void BM_TickCopy(benchmark::State& state) {
  core::World w(scene_of(static_cast<int>(state.range(0))));
  core::State copy = w.state();
  for (auto _ : state) {
    benchmark::DoNotOptimize(core::copy_state_into(w.state(), copy));
    benchmark::ClobberMemory();
  }
  counters(state, w);
}

void BM_EncodeAndSerialise(benchmark::State& state) {
  core::World w(scene_of(static_cast<int>(state.range(0))));
  const server::SnapshotScene scene{"x", "x", "", {}, 1e-3, 4};
  for (auto _ : state) {
    dds::Sample<kudaku_WorldSnapshot> s;
    server::encode_snapshot(w.state(), 0, 0, scene, s);
    benchmark::DoNotOptimize(cdr_bytes(*s));
  }
  counters(state, w);
}

BENCHMARK(BM_TickCopy)->Arg(0)->Arg(1000)->Arg(10000)->Arg(100000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_EncodeAndSerialise)->Arg(0)->Arg(1000)->Arg(10000)->Arg(100000)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
