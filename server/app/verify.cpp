#include "app/verify.hpp"

#include <algorithm>

#include <cinttypes>
#include <cstdio>
#include <map>
#include <memory>
#include <stdexcept>
#include <vector>

#include "common/state_hash.hpp"
#include "config/scene_loader.hpp"
#include "core/world.hpp"
#include "dds/cdr.hpp"
#include "mcap/reader.hpp"

namespace kudaku::server {

namespace {

struct RecordedScene {
  std::string path, yaml, server_version;
  std::vector<std::string> overrides;
  double dt = 0;
};

struct Input {
  double position[3];
  double orientation[4];
};

struct Generation {
  std::optional<RecordedScene> scene;
  std::map<std::uint64_t, std::map<std::uint32_t, Input>> inputs;  // tick -> tool_id -> pose
  std::map<std::uint64_t, std::uint64_t> hashes;                   // tick -> state_hash
  std::uint64_t conflicting_tick = 0;  // two statuses of one tick with different hashes
};

std::string hex(std::uint64_t v) {
  char b[24];
  std::snprintf(b, sizeof b, "%016" PRIx64, v);
  return b;
}

template <dds::TopicType T>
void decode_or_throw(const mcap::File& f, const mcap::Message& m, dds::Sample<T>& s,
                     const std::string& path) {
  std::string error;
  if (!dds::decode(f.data(m), s, error))
    throw std::runtime_error(path + ": " + f.channel(m).topic + " message at log time " +
                             std::to_string(m.log_time) + ": " + error);
}

VerifyResult verify_generation(std::uint32_t generation, const Generation& g,
                               const VerifyOptions& options);

}  // namespace

const VerifyResult* VerifyReport::first_failure() const {
  for (const VerifyResult& r : generations)
    if (r.outcome != VerifyOutcome::kMatch) return &r;
  return nullptr;
}

VerifyReport verify_recording(const std::string& path, const VerifyOptions& options) {
  const mcap::File f = mcap::read_file(path);
  VerifyReport report;
  report.truncated_file = f.truncated;

  std::map<std::uint32_t, Generation> gens;
  bool any_scene = false, any_status = false;
  for (const mcap::Message& m : f.messages) {
    const std::string& topic = f.channel(m).topic;
    if (topic == kudaku_TOPIC_SCENE_INFO) {
      dds::Sample<kudaku_SceneInfo> s;
      decode_or_throw(f, m, s, path);
      RecordedScene sc;
      sc.path = s->scene_path ? s->scene_path : "";
      sc.yaml = s->scene_yaml ? s->scene_yaml : "";
      for (std::uint32_t i = 0; i < s->overrides._length; ++i)
        sc.overrides.emplace_back(s->overrides._buffer[i] ? s->overrides._buffer[i] : "");
      sc.dt = s->dt;
      sc.server_version = s->server_version ? s->server_version : "";
      gens[s->generation].scene = std::move(sc);
      any_scene = true;
    } else if (topic == kudaku_TOPIC_TOOL_INPUT) {
      dds::Sample<kudaku_ToolInput> s;
      decode_or_throw(f, m, s, path);
      Input in;
      for (int i = 0; i < 3; ++i) in.position[i] = s->position[i];
      for (int i = 0; i < 4; ++i) in.orientation[i] = s->orientation[i];
      gens[s->generation].inputs[s->tick][s->tool_id] = in;
    } else if (topic == kudaku_TOPIC_SIM_STATUS) {
      dds::Sample<kudaku_SimStatus> s;
      decode_or_throw(f, m, s, path);
      if (s->run_state != kudaku_RUN_STATE_RUNNING && s->run_state != kudaku_RUN_STATE_PAUSED &&
          s->run_state != kudaku_RUN_STATE_STOPPING)
        continue;
      any_status = true;
      Generation& g = gens[s->generation];
      const auto [it, inserted] = g.hashes.emplace(s->tick, s->state_hash);
      if (!inserted && it->second != s->state_hash && g.conflicting_tick == 0)
        g.conflicting_tick = s->tick;
    }
  }
  if (!any_scene)
    throw std::runtime_error(path + ": no kudaku/SceneInfo message: record every topic (the "
                             "default of kudaku-record) or at least SceneInfo, ToolInput and "
                             "SimStatus");
  if (!any_status)
    throw std::runtime_error(path + ": no kudaku/SimStatus message: there is nothing to compare");

  // Which generations: the requested one, or every one that starts at tick 0 in the recording.
  // A tool scene starts there when the tool input of tick 1 was recorded; a scene without a
  // tool needs no input, so any recorded generation will do.
  auto starts_at_zero = [](const Generation& g) {
    if (!g.scene || g.hashes.empty()) return false;
    core::SceneDesc d;
    try {
      d = config::load_scene_string(g.scene->yaml, g.scene->path, g.scene->overrides);
    } catch (const std::exception&) {
      return true;  // verify it, to report that it no longer loads
    }
    std::size_t tools = 0;
    for (const core::BodyDesc& b : d.bodies) tools += b.tool.enabled ? 1 : 0;
    if (tools == 0) return true;
    const auto it = g.inputs.find(1);
    return it != g.inputs.end() && it->second.size() >= tools;
  };
  if (options.generation) {
    const auto it = gens.find(*options.generation);
    if (it == gens.end() || !it->second.scene) {
      report.message = "generation " + std::to_string(*options.generation) +
                       " has no SceneInfo in the recording";
      return report;
    }
    report.generations.push_back(verify_generation(it->first, it->second, options));
  } else {
    for (const auto& [gen, g] : gens) {
      if (starts_at_zero(g))
        report.generations.push_back(verify_generation(gen, g, options));
      else
        report.partial_generations.push_back(gen);
    }
    if (report.generations.empty()) {
      report.message = "no scene generation is recorded from its first tick (the tool input of "
                       "tick 1 is missing): start kudaku-record with --reset, or before the server";
      return report;
    }
  }
  report.outcome = VerifyOutcome::kMatch;
  for (const VerifyResult& r : report.generations) {
    if (r.outcome == VerifyOutcome::kMismatch) {
      report.outcome = VerifyOutcome::kMismatch;
      break;
    }
    if (r.outcome == VerifyOutcome::kIncomplete) report.outcome = VerifyOutcome::kIncomplete;
  }
  return report;
}

namespace {

VerifyResult verify_generation(std::uint32_t generation, const Generation& g,
                               const VerifyOptions& options) {
  VerifyResult r;
  r.generation = generation;
  r.scene_path = g.scene->path;

  // A recording made by another build may hold a scene this build no longer loads or steps (a key
  // removed, a value refused): then it no longer verifies, and the message says which build made it.
  const std::string build_note =
      g.scene->server_version != KUDAKU_VERSION
          ? "; the recording's server is kudaku " + g.scene->server_version + ", this is " + KUDAKU_VERSION
          : std::string();
  core::SceneDesc desc;
  std::unique_ptr<core::World> world_ptr;
  try {
    desc = config::load_scene_string(g.scene->yaml, g.scene->path, g.scene->overrides);
    core::WorldOptions wo;
    wo.threads = options.threads;
    world_ptr = std::make_unique<core::World>(desc, wo);
  } catch (const std::exception& e) {
    r.outcome = VerifyOutcome::kMismatch;
    r.message = std::string("the recorded scene does not run in this build: ") + e.what() + build_note;
    return r;
  }
  if (desc.dt_s != g.scene->dt) {
    r.message = "the recorded scene loads with dt " + std::to_string(desc.dt_s) +
                " s, but the server ran it with dt " + std::to_string(g.scene->dt) + " s";
    return r;
  }
  core::World& world = *world_ptr;
  const core::Model& model = world.model();
  // ToolInput.tool_id is the tool's body index.
  std::vector<std::pair<std::uint32_t, core::Index>> tools;  // (tool_id, tool index)
  for (core::Index k = 0; k < model.tools.size(); ++k)
    tools.emplace_back(static_cast<std::uint32_t>(model.tools[k].body), k);

  if (g.hashes.empty()) {
    r.message = "generation " + std::to_string(r.generation) + " has no SimStatus";
    return r;
  }
  std::uint64_t last = g.hashes.rbegin()->first;
  const std::uint64_t first_recorded = g.hashes.begin()->first;
  // The server writes a tick's ToolInput from its publisher thread, a moment after the tick's
  // SimStatus: a recording's last statuses (the end of a session, a cut file) may be ahead of
  // its last inputs. They cannot be re-simulated, and are not compared; a missing input before
  // the last one recorded is still a gap.
  if (!tools.empty() && !g.inputs.empty()) last = std::min(last, g.inputs.rbegin()->first);
  if (!tools.empty()) {
    const auto it = g.inputs.find(1);
    if (it == g.inputs.end() || it->second.size() < tools.size()) {
      r.message = "generation " + std::to_string(r.generation) +
                  " is not recorded from its first tick (no tool input for tick 1)";
      return r;
    }
  }

  auto compare = [&](std::uint64_t tick) {
    const auto it = g.hashes.find(tick);
    if (it == g.hashes.end()) {
      if (tick >= first_recorded) ++r.statuses_missing;
      return true;
    }
    ++r.ticks_compared;
    const std::uint64_t h = state_hash(world.state());
    if (h == it->second) return true;
    r.outcome = VerifyOutcome::kMismatch;
    r.first_difference_tick = tick;
    r.recorded_hash = it->second;
    r.simulated_hash = h;
    return false;
  };
  auto mismatch_message = [&] {
    r.message = "first difference at tick " + std::to_string(r.first_difference_tick) +
                ": recorded state hash " + hex(r.recorded_hash) + ", re-simulated " +
                hex(r.simulated_hash) + " (ticks before it match: " +
                std::to_string(r.ticks_compared - 1) + " compared)";
    if (!build_note.empty()) r.message += build_note + ": builds of different sources may compute different bits";
  };
  if (!compare(0)) {
    mismatch_message();
    return r;
  }
  for (std::uint64_t tick = 1; tick <= last; ++tick) {
    if (!tools.empty()) {
      const auto it = g.inputs.find(tick);
      for (const auto& [tool_id, k] : tools) {
        const Input* in = nullptr;
        if (it != g.inputs.end())
          if (const auto jt = it->second.find(tool_id); jt != it->second.end()) in = &jt->second;
        if (in == nullptr) {
          r.message = "the recording has no tool input of tool " + std::to_string(tool_id) +
                      " for tick " + std::to_string(tick) + " (lost in transport or cut); the " +
                      std::to_string(r.ticks_compared) + " ticks compared before it match";
          return r;
        }
        world.set_tool_target(
            k, core::Vec3(in->position[0], in->position[1], in->position[2]),
            core::Quat(in->orientation[0], in->orientation[1], in->orientation[2],
                       in->orientation[3]));
      }
    }
    world.step();
    ++r.ticks_simulated;
    if (!compare(tick)) {
      mismatch_message();
      return r;
    }
    if (options.progress && tick % 1000 == 0) options.progress(tick, last);
  }
  if (g.conflicting_tick != 0) {
    r.outcome = VerifyOutcome::kMismatch;
    r.first_difference_tick = g.conflicting_tick;
    r.message = "the recording holds two different state hashes for tick " +
                std::to_string(g.conflicting_tick);
    return r;
  }
  r.outcome = VerifyOutcome::kMatch;
  r.message = "all " + std::to_string(r.ticks_compared) + " recorded ticks match (" +
              std::to_string(r.ticks_simulated) + " ticks re-simulated, generation " +
              std::to_string(r.generation) + ", " + r.scene_path + ")";
  if (r.statuses_missing != 0)
    r.message += "; " + std::to_string(r.statuses_missing) +
                 " ticks had no recorded SimStatus and were stepped without a comparison";
  return r;
}

}  // namespace

}  // namespace kudaku::server
