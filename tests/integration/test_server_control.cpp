// SimControlRequest / SimControlReply against a ServerLoop driven tick by tick in-process, with a
// client on its own participant of a loopback domain: pause and resume, reset, load scene (and
// its refusals), set parameter, unknown commands, repeated and batched requests; and what the
// worker thread publishes (BodyState every state_every ticks, SimProfile windows); SNAPSHOT and
// the WorldSnapshot it asks for.
//
// Nothing here waits on a sleep or judges a duration: every wait is for a condition (a sample
// that must come), with a generous timeout that only turns a hang into a failure. The worker
// thread is started only around the moments a BodyState or SimProfile must be published, so
// that the tick's try-lock hand-off (which by design drops a snapshot when the worker is busy)
// cannot make a test depend on scheduling.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "app/server_loop.hpp"
#include "app/world_snapshot.hpp"
#include "common/state_hash.hpp"
#include "config/scene_loader.hpp"
#include "dds/kudaku_dds.hpp"

namespace kudaku::server {
namespace {

namespace kd = kudaku::dds;

// Distinct per test (tests/integration uses 60..99; this file 90..99).
enum Domain : dds_domainid_t {
  kPauseResume = 90,
  kReset,
  kLoadScene,
  kLoadErrors,
  kSetParameter,
  kUnknownAndRepeated,
  kBatched,
  kBodyState,
  kProfile,
  kSnapshot = 185,  // issue 14's range, 184-189
};

constexpr dds_duration_t kTimeout = DDS_SECS(10);

std::string source_path(const std::string& rel) { return std::string(KUDAKU_SOURCE_DIR) + "/" + rel; }

// Takes every sample available on `reader` (loaned, so any type works) and calls f on each valid
// one, in the order Cyclone delivers them (per instance: reception order).
template <class T, class F>
int take_each(dds_entity_t reader, F&& f) {
  constexpr std::size_t kMax = 64;
  int total = 0;
  for (;;) {
    void* buf[kMax] = {};
    dds_sample_info_t info[kMax];
    const dds_return_t n = dds_take(reader, buf, info, kMax, kMax);
    if (n <= 0) break;
    for (dds_return_t i = 0; i < n; ++i)
      if (info[i].valid_data) {
        f(*static_cast<const T*>(buf[i]));
        ++total;
      }
    dds_return_loan(reader, buf, n);
    if (static_cast<std::size_t>(n) < kMax) break;
  }
  return total;
}

// A BodyState sample, copied out of the loan.
struct StateCopy {
  std::uint32_t body_id = 0;
  std::uint64_t tick = 0;
  std::uint32_t generation = 0;
  std::vector<std::array<float, 3>> positions;
  std::vector<std::uint8_t> spring_state;
  std::uint32_t fragment_count = 0;
  std::uint8_t outcome = 0;
};

// The spring state the protocol defines, computed from the world directly.
std::uint8_t expected_spring_state(const core::World& w, core::Index sp) {
  const core::State& st = w.state();
  if (!st.spring_connected[sp]) return kudaku_SPRING_BROKEN;
  return st.spring_yield_ratio[sp] > w.model().spring_initial_yield_ratio[sp] ? kudaku_SPRING_YIELDED
                                                                              : kudaku_SPRING_ELASTIC;
}

struct ControlRig {
  explicit ControlRig(dds_domainid_t id, std::vector<std::string> sets = {},
                      std::string client = "test-client")
      : domain(id, kd::loopback_config()), server_participant(domain), participant(domain),
        client_id(std::move(client)) {
    cfg = config::load_server_config_file(source_path("config/server.yaml"), sets);
    profile = make_profile(cfg.device);
    scene = load_scene_for_device(cfg.scene, {}, profile);
    loop = std::make_unique<ServerLoop>(cfg, profile, scene, server_participant);

    req_topic = std::make_unique<kd::Topic<kudaku_SimControlRequest>>(participant);
    reply_topic = std::make_unique<kd::Topic<kudaku_SimControlReply>>(participant);
    status_topic = std::make_unique<kd::Topic<kudaku_SimStatus>>(participant);
    topo_topic = std::make_unique<kd::Topic<kudaku_BodyTopology>>(participant);
    state_topic = std::make_unique<kd::Topic<kudaku_BodyState>>(participant);
    profile_topic = std::make_unique<kd::Topic<kudaku_SimProfile>>(participant);
    cmd_topic = std::make_unique<kd::Topic<kudaku_ToolCommand>>(participant);
    requests = std::make_unique<kd::Writer<kudaku_SimControlRequest>>(*req_topic);
    replies = std::make_unique<kd::Reader<kudaku_SimControlReply>>(*reply_topic);
    status = std::make_unique<kd::Reader<kudaku_SimStatus>>(*status_topic);
    // Deep histories (same best-effort volatile stream otherwise): every sample the worker
    // publishes is kept until the test takes it, so a check can see all of them.
    const kd::Qos deep = kd::preset_qos(kd::QosPreset::kStream).keep_last(256);
    states = std::make_unique<kd::Reader<kudaku_BodyState>>(*state_topic, deep);
    profiles = std::make_unique<kd::Reader<kudaku_SimProfile>>(*profile_topic, deep);
    commands = std::make_unique<kd::Writer<kudaku_ToolCommand>>(*cmd_topic);
  }

  ~ControlRig() { loop->stop_worker(); }

  // The control pattern of docs/protocol.md: both directions matched before the first request.
  void connect() {
    ASSERT_TRUE(requests->wait_for_readers(1, kTimeout));
    ASSERT_TRUE(replies->wait_for_writers(1, kTimeout));
    ASSERT_TRUE(status->wait_for_writers(1, kTimeout));
    ASSERT_TRUE(commands->wait_for_readers(1, kTimeout));
  }

  std::uint64_t send(kudaku_ControlCommand command, const std::string& argument = "",
                     const std::string& value = "", std::uint64_t request_id = 0,
                     const std::string& client = "") {
    kudaku_SimControlRequest r{};
    std::snprintf(r.client_id, sizeof r.client_id, "%s", (client.empty() ? client_id : client).c_str());
    r.request_id = request_id != 0 ? request_id : ++next_request_id;
    r.command = command;
    std::snprintf(r.argument, sizeof r.argument, "%s", argument.c_str());
    std::snprintf(r.value, sizeof r.value, "%s", value.c_str());
    EXPECT_EQ(requests->write(r), DDS_RETCODE_OK);
    return r.request_id;
  }

  // Takes every reply that has arrived into `received`, in order.
  void collect_replies() {
    take_each<kudaku_SimControlReply>(replies->handle(),
                                      [&](const kudaku_SimControlReply& r) { received.push_back(r); });
  }

  // Lets the control plane handle requests until `count` replies to (client, request_id) have
  // arrived in total; returns the last of them. With `ticking`, the loop ticks between passes
  // (what PAUSE, RESUME, RESET and LOAD_SCENE need: the tick carries them out).
  kudaku_SimControlReply await_reply(std::uint64_t request_id, const std::string& client = "",
                                     std::size_t count = 1, bool ticking = false) {
    const std::string who = client.empty() ? client_id : client;
    auto matching = [&] {
      std::vector<kudaku_SimControlReply> m;
      for (const kudaku_SimControlReply& r : received)
        if (who == r.client_id && r.request_id == request_id) m.push_back(r);
      return m;
    };
    const dds_time_t deadline = dds_time() + kTimeout;
    for (;;) {
      loop->service_control();
      collect_replies();
      const auto m = matching();
      if (m.size() >= count) return m[count - 1];
      if (dds_time() > deadline) {
        ADD_FAILURE() << "no reply to request " << request_id << " of " << who;
        return kudaku_SimControlReply{};
      }
      if (ticking) {
        tick();
      } else {
        replies->wait(DDS_MSECS(20));
      }
    }
  }

  kudaku_SimControlReply request(kudaku_ControlCommand command, const std::string& argument = "",
                                 const std::string& value = "") {
    return await_reply(send(command, argument, value), "", 1, needs_tick(command));
  }
  static bool needs_tick(kudaku_ControlCommand c) { return c != kudaku_CONTROL_SET_PARAMETER; }

  // One tick; returns its SimStatus (waits for the delivery).
  kudaku_SimStatus tick() {
    loop->tick(0);
    EXPECT_TRUE(loop->flush_outputs());  // the output thread wrote the status
    kudaku_SimStatus s{};
    const dds_time_t deadline = dds_time() + kTimeout;
    while (status->take_latest(s) != 1) {
      if (dds_time() > deadline) {
        ADD_FAILURE() << "no SimStatus";
        break;
      }
      status->wait(DDS_MSECS(20));
    }
    return s;
  }

  void collect_states() {
    take_each<kudaku_BodyState>(states->handle(), [&](const kudaku_BodyState& s) {
      StateCopy c;
      c.body_id = s.body_id;
      c.tick = s.tick;
      c.generation = s.generation;
      for (std::uint32_t i = 0; i < s.positions._length; ++i)
        c.positions.push_back({s.positions._buffer[i].x, s.positions._buffer[i].y,
                               s.positions._buffer[i].z});
      c.spring_state.assign(s.spring_state._buffer, s.spring_state._buffer + s.spring_state._length);
      c.fragment_count = s.fragment_count;
      c.outcome = s.outcome;
      state_log.push_back(std::move(c));
    });
  }

  // With the worker stopped (so the tick's hand-off cannot find it busy): runs the worker until
  // the BodyState of `tick` has arrived for every body, stops it again, and returns those
  // samples by body id. Every other sample that arrived stays in state_log.
  std::vector<StateCopy> publish_states(std::uint64_t tick) {
    const std::size_t bodies = loop->world().model().bodies.size();
    std::vector<StateCopy> out(bodies);
    std::vector<bool> have(bodies, false);
    loop->start_worker();
    const dds_time_t deadline = dds_time() + kTimeout;
    std::size_t seen = state_log.size();
    while (std::count(have.begin(), have.end(), true) < static_cast<std::ptrdiff_t>(bodies)) {
      collect_states();
      for (; seen < state_log.size(); ++seen) {
        const StateCopy& c = state_log[seen];
        if (c.tick == tick && c.body_id < bodies) {
          have[c.body_id] = true;
          out[c.body_id] = c;
        }
      }
      if (dds_time() > deadline) {
        ADD_FAILURE() << "no BodyState of tick " << tick << " for every body";
        break;
      }
      states->wait(DDS_MSECS(20));
    }
    loop->stop_worker();
    return out;
  }

  // The current topology of every body as a reader created now (a late joiner) receives it:
  // waits until `bodies` instances of generation `generation` have arrived.
  // Returns (body id, name) sorted; optionally the mass counts and every body id seen.
  std::vector<std::pair<std::uint32_t, std::string>> late_topology(
      std::uint32_t generation, std::size_t bodies,
      std::vector<std::uint32_t>* mass_counts = nullptr, std::set<std::uint32_t>* ids = nullptr) {
    kd::Reader<kudaku_BodyTopology> reader(*topo_topic, 16);
    std::vector<std::pair<std::uint32_t, std::string>> got;
    const dds_time_t deadline = dds_time() + kTimeout;
    while (got.size() < bodies) {
      take_each<kudaku_BodyTopology>(reader.handle(), [&](const kudaku_BodyTopology& t) {
        if (ids != nullptr) ids->insert(t.body_id);
        EXPECT_EQ(t.generation, generation) << "body " << t.body_id;
        if (t.generation != generation) return;
        got.emplace_back(t.body_id, t.name);
        if (mass_counts != nullptr) {
          if (mass_counts->size() <= t.body_id) mass_counts->resize(t.body_id + 1);
          (*mass_counts)[t.body_id] = t.mass_count;
        }
      });
      if (got.size() >= bodies) break;
      if (dds_time() > deadline) {
        ADD_FAILURE() << "topology of generation " << generation << ": " << got.size() << " of "
                      << bodies << " bodies";
        break;
      }
      reader.wait(DDS_MSECS(20));
    }
    std::sort(got.begin(), got.end());
    return got;
  }

  kd::Domain domain;
  kd::Participant server_participant;
  kd::Participant participant;  // the client's
  std::string client_id;
  config::ServerConfig cfg;
  haptics::DeviceProfile profile;
  LoadedScene scene;
  std::unique_ptr<ServerLoop> loop;
  std::unique_ptr<kd::Topic<kudaku_SimControlRequest>> req_topic;
  std::unique_ptr<kd::Topic<kudaku_SimControlReply>> reply_topic;
  std::unique_ptr<kd::Topic<kudaku_SimStatus>> status_topic;
  std::unique_ptr<kd::Topic<kudaku_BodyTopology>> topo_topic;
  std::unique_ptr<kd::Topic<kudaku_BodyState>> state_topic;
  std::unique_ptr<kd::Topic<kudaku_SimProfile>> profile_topic;
  std::unique_ptr<kd::Topic<kudaku_ToolCommand>> cmd_topic;
  std::unique_ptr<kd::Writer<kudaku_SimControlRequest>> requests;
  std::unique_ptr<kd::Reader<kudaku_SimControlReply>> replies;
  std::unique_ptr<kd::Reader<kudaku_SimStatus>> status;
  std::unique_ptr<kd::Reader<kudaku_BodyState>> states;
  std::unique_ptr<kd::Reader<kudaku_SimProfile>> profiles;
  std::unique_ptr<kd::Writer<kudaku_ToolCommand>> commands;
  std::vector<kudaku_SimControlReply> received;
  std::vector<StateCopy> state_log;
  std::uint64_t next_request_id = 0;
};

std::uint64_t hash_of(const core::World& w) { return state_hash(w.state()); }

TEST(ServerControl, PauseStopsTheWorldAndResumeRestartsIt) {
  ControlRig r(kPauseResume);
  ASSERT_NO_FATAL_FAILURE(r.connect());
  kudaku_SimStatus s{};
  for (int k = 0; k < 5; ++k) s = r.tick();
  EXPECT_EQ(s.tick, 5u);
  EXPECT_EQ(s.run_state, kudaku_RUN_STATE_RUNNING);

  const kudaku_SimControlReply paused = r.request(kudaku_CONTROL_PAUSE);
  EXPECT_TRUE(paused.ok) << paused.message;
  EXPECT_EQ(paused.effective_tick, 5u);
  EXPECT_EQ(paused.generation, 0u);
  EXPECT_TRUE(r.loop->paused());
  const std::uint64_t frozen_hash = hash_of(r.loop->world());
  const std::uint64_t loop_ticks = r.loop->loop_ticks();
  for (int k = 0; k < 20; ++k) {
    s = r.tick();
    EXPECT_EQ(s.tick, 5u) << k;
    EXPECT_EQ(s.run_state, kudaku_RUN_STATE_PAUSED) << k;
    EXPECT_EQ(s.state_hash, frozen_hash) << k;
    EXPECT_EQ(s.step_compute_ns, 0) << k;
  }
  EXPECT_EQ(r.loop->world().state().tick, 5u);
  EXPECT_EQ(r.loop->loop_ticks(), loop_ticks + 20);  // the schedule went on

  const kudaku_SimControlReply resumed = r.request(kudaku_CONTROL_RESUME);
  EXPECT_TRUE(resumed.ok) << resumed.message;
  EXPECT_EQ(resumed.effective_tick, 5u);
  EXPECT_FALSE(r.loop->paused());
  const std::uint64_t resumed_at = r.loop->world().state().tick;  // the resuming tick stepped
  EXPECT_EQ(resumed_at, 6u);
  for (int k = 0; k < 10; ++k) {
    s = r.tick();
    EXPECT_EQ(s.tick, resumed_at + 1 + static_cast<std::uint64_t>(k));
    EXPECT_EQ(s.run_state, kudaku_RUN_STATE_RUNNING);
  }
  EXPECT_NE(s.state_hash, frozen_hash);

  // Pausing did not change the simulation: the stepped ticks equal as many of a fresh world.
  core::World fresh(r.scene.desc);
  for (std::uint64_t k = 0; k < s.tick; ++k) fresh.step();
  EXPECT_EQ(s.state_hash, hash_of(fresh));
}

TEST(ServerControl, ResetRebuildsTheSceneAndRepublishesTheTopology) {
  ControlRig r(kReset);
  ASSERT_NO_FATAL_FAILURE(r.connect());
  // Drive the world away from its initial state: the tool down by 5 mm.
  const core::Vec3 start = r.loop->world().state().tool_target_position_m[0];
  for (int k = 1; k <= 100; ++k) {
    kudaku_ToolCommand c{};
    c.tool_id = 1;  // poke.yaml: the tool is body 1
    c.seq = static_cast<std::uint64_t>(k);
    c.position[0] = start.x();
    c.position[1] = start.y();
    c.position[2] = start.z() - 0.05e-3 * k;
    c.orientation[0] = 1;
    c.engaged = true;
    ASSERT_EQ(r.commands->write(c), DDS_RETCODE_OK);
    r.tick();
  }
  // The device leaves: its tool is free again after the watchdog time (nothing drives it).
  for (int k = 0; k < 30; ++k) r.tick();
  core::World fresh(r.scene.desc);
  ASSERT_NE(hash_of(r.loop->world()), hash_of(fresh));
  ASSERT_EQ(r.late_topology(0, 2).size(), 2u);

  const kudaku_SimControlReply reply = r.request(kudaku_CONTROL_RESET);
  EXPECT_TRUE(reply.ok) << reply.message;
  EXPECT_EQ(reply.generation, 1u);
  EXPECT_EQ(reply.effective_tick, 0u);
  EXPECT_EQ(r.loop->generation(), 1u);
  EXPECT_EQ(r.loop->world().state().tick, 0u);
  EXPECT_EQ(hash_of(r.loop->world()), hash_of(fresh));  // exactly the freshly built world

  // A reader that joins now gets the new generation of every body.
  const auto topo = r.late_topology(1, 2);
  ASSERT_EQ(topo.size(), 2u);
  EXPECT_EQ(topo[0].second, "block");
  EXPECT_EQ(topo[1].second, "tool");

  // And it runs on from there exactly as the fresh world does.
  for (int k = 1; k <= 30; ++k) {
    const kudaku_SimStatus s = r.tick();
    fresh.step();
    EXPECT_EQ(s.tick, static_cast<std::uint64_t>(k));
    EXPECT_EQ(s.generation, 1u);
    EXPECT_EQ(s.state_hash, hash_of(fresh)) << k;
  }
}

TEST(ServerControl, LoadSceneReplacesTheWorld) {
  ControlRig r(kLoadScene);
  ASSERT_NO_FATAL_FAILURE(r.connect());
  for (int k = 0; k < 10; ++k) r.tick();
  const std::string path = source_path("config/scenes/drop.yaml");
  const kudaku_SimControlReply reply = r.request(kudaku_CONTROL_LOAD_SCENE, "drop");
  ASSERT_TRUE(reply.ok) << reply.message;
  EXPECT_EQ(reply.generation, 1u);
  EXPECT_EQ(reply.effective_tick, 0u);
  EXPECT_NE(std::string(reply.message).find("drop.yaml"), std::string::npos) << reply.message;

  const core::Model& m = r.loop->world().model();
  ASSERT_EQ(m.bodies.size(), 1u);
  EXPECT_EQ(m.body_names[0], "ball");
  EXPECT_TRUE(m.tools.empty());

  // Topology: the ball, generation 1; the block and the tool of the old scene are gone (the
  // tool's instance, body 1, disposed, so a late joiner never sees it).
  std::vector<std::uint32_t> masses;
  std::set<std::uint32_t> ids;
  const auto topo = r.late_topology(1, 1, &masses, &ids);
  ASSERT_EQ(topo.size(), 1u);
  EXPECT_EQ(topo[0].first, 0u);
  EXPECT_EQ(topo[0].second, "ball");
  EXPECT_EQ(masses.at(0), 381u);  // docs: a sphere of radius 0.04 m at L = 0.01 m
  EXPECT_EQ(ids.count(1), 0u);

  // The new world runs exactly as drop.yaml built offline.
  core::World fresh(load_scene_for_device(path, {}, r.profile).desc);
  for (int k = 1; k <= 20; ++k) {
    const kudaku_SimStatus s = r.tick();
    fresh.step();
    EXPECT_EQ(s.tick, static_cast<std::uint64_t>(k));
    EXPECT_EQ(s.generation, 1u);
    EXPECT_EQ(s.state_hash, hash_of(fresh)) << k;
  }
}

TEST(ServerControl, ABadSceneIsRefusedWithTheLoadersMessageAndTheOldWorldRuns) {
  // A scenes directory of its own, with one scene that has an out-of-range value: drop.yaml with
  // k1 = -3.
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("kudaku_ctl_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  std::string bad_text;
  {
    std::ifstream in(source_path("config/scenes/drop.yaml"));
    std::string line;
    while (std::getline(in, line)) {
      const std::size_t at = line.find("k1: 45");
      if (at != std::string::npos) line.replace(at, 6, "k1: -3");
      bad_text += line + "\n";
    }
    std::ofstream((dir / "bad.yaml").string()) << bad_text;
  }
  ControlRig r(kLoadErrors, {"scenes.dir=" + dir.string()});
  ASSERT_NO_FATAL_FAILURE(r.connect());
  core::World fresh(r.scene.desc);
  std::uint64_t ticks = 0;
  auto run_on = [&](int n) {  // the old world keeps stepping, exactly as before
    for (int k = 0; k < n; ++k) {
      const kudaku_SimStatus s = r.tick();
      fresh.step();
      ++ticks;
      EXPECT_EQ(s.tick, ticks);
      EXPECT_EQ(s.generation, 0u);
      EXPECT_EQ(s.state_hash, hash_of(fresh));
    }
  };
  // Refusals that need no ticks: the request is answered by the control plane (the load
  // thread refuses it), and the world stepped by ticks in between stays the old one.
  auto refused = [&](const std::string& name) {
    const std::uint64_t id = r.send(kudaku_CONTROL_LOAD_SCENE, name);
    const dds_time_t deadline = dds_time() + kTimeout;
    for (;;) {
      r.loop->service_control();
      r.collect_replies();
      for (const kudaku_SimControlReply& x : r.received)
        if (x.request_id == id) return x;
      if (dds_time() > deadline) {
        ADD_FAILURE() << "no reply for " << name;
        return kudaku_SimControlReply{};
      }
      run_on(1);
    }
  };
  run_on(5);

  // A missing scene.
  kudaku_SimControlReply reply = refused("none");
  EXPECT_FALSE(reply.ok);
  EXPECT_EQ(reply.effective_tick, 0u);
  EXPECT_EQ(reply.generation, 0u);
  EXPECT_NE(std::string(reply.message).find("'none'"), std::string::npos) << reply.message;
  EXPECT_NE(std::string(reply.message).find("no such scene"), std::string::npos) << reply.message;
  EXPECT_EQ(std::string(reply.message).find(dir.string()), std::string::npos)
      << "a reply never names the server's directories: " << reply.message;
  run_on(5);

  // The out-of-range value: the loader's message, naming the scene, line, key, value and range.
  reply = refused("bad");
  const std::string msg(reply.message);
  std::string expected;
  try {
    (void)load_scene_text_for_device(bad_text, "bad.yaml", {}, r.profile);
  } catch (const config::ConfigError& e) {
    expected = e.what();
  }
  EXPECT_FALSE(reply.ok);
  EXPECT_EQ(reply.generation, 0u);
  EXPECT_EQ(msg, expected.substr(0, 255));
  EXPECT_EQ(msg.rfind("bad.yaml:", 0), 0u) << msg;           // scene:line:col first
  EXPECT_NE(msg.find("k1"), std::string::npos) << msg;      // the key
  EXPECT_NE(msg.find("-3"), std::string::npos) << msg;      // the value
  EXPECT_NE(msg.find("allowed"), std::string::npos) << msg; // the range
  std::printf("refusal: %s\n", msg.c_str());
  run_on(5);

  // No argument at all, an absolute path, a way out of the directory.
  for (const char* name : {"", "/etc/passwd", "../server.yaml", "a/../../x"}) {
    reply = refused(name);
    EXPECT_FALSE(reply.ok) << name;
    EXPECT_NE(std::string(reply.message).find("LOAD_SCENE"), std::string::npos) << reply.message;
  }
  run_on(5);

  EXPECT_EQ(r.loop->generation(), 0u);
  EXPECT_EQ(r.loop->world().model().bodies.size(), 2u);
  ASSERT_EQ(r.late_topology(0, 2).size(), 2u);  // still the old scene's, generation 0
  std::filesystem::remove_all(dir);
}

TEST(ServerControl, SetParameterChangesTheStateRateAndRefusesBadOnes) {
  ControlRig r(kSetParameter);
  ASSERT_NO_FATAL_FAILURE(r.connect());
  ASSERT_EQ(r.cfg.state_every_ticks, 10);

  // Refusals first, each with a reason; none of them changes anything.
  struct Bad {
    const char* name;
    const char* value;
    const char* reason;
  };
  for (const Bad& b : {Bad{"gravity", "9.81", "unknown parameter 'gravity'"},
                       Bad{"", "1", "unknown parameter ''"},
                       Bad{"state_every", "0", "[1, 100000]"},
                       Bad{"state_every", "-2", "[1, 100000]"},
                       Bad{"state_every", "100001", "[1, 100000]"},
                       Bad{"state_every", "3x", "[1, 100000]"},
                       Bad{"state_every", "", "[1, 100000]"},
                       Bad{"state_every", "abc", "[1, 100000]"},
                       Bad{"log_level", "loud", "trace, debug"}}) {
    const kudaku_SimControlReply reply = r.request(kudaku_CONTROL_SET_PARAMETER, b.name, b.value);
    EXPECT_FALSE(reply.ok) << b.name << " = " << b.value;
    EXPECT_EQ(reply.effective_tick, 0u);
    EXPECT_NE(std::string(reply.message).find(b.reason), std::string::npos)
        << b.name << " = " << b.value << ": " << reply.message;
  }
  // log_level is settable (and set back: spdlog's level is process-wide).
  EXPECT_TRUE(r.request(kudaku_CONTROL_SET_PARAMETER, "log_level", "warn").ok);
  EXPECT_TRUE(r.request(kudaku_CONTROL_SET_PARAMETER, "log_level", "info").ok);

  // The default rate: a BodyState at ticks 10 and 20.
  for (std::uint64_t t = 1; t <= 20; ++t) {
    r.tick();
    if (t % 10 == 0) {
      EXPECT_EQ(r.publish_states(t)[0].tick, t);
    }
  }

  const kudaku_SimControlReply reply = r.request(kudaku_CONTROL_SET_PARAMETER, "state_every", "3");
  EXPECT_TRUE(reply.ok) << reply.message;
  EXPECT_EQ(reply.effective_tick, 20u);
  EXPECT_NE(std::string(reply.message).find("state_every = 3"), std::string::npos) << reply.message;
  // Every multiple of 3 now, deterministically (the worker is idle at each of them).
  for (std::uint64_t t = 21; t <= 45; ++t) {
    r.tick();
    if (t % 3 == 0) {
      const auto s = r.publish_states(t);
      EXPECT_EQ(s[0].tick, t);
      EXPECT_EQ(s[1].tick, t);
    }
  }
  // And with the worker running all along, whatever it publishes is on a multiple of 3.
  r.loop->start_worker();
  for (int k = 0; k < 60; ++k) r.tick();
  r.loop->stop_worker();
  r.collect_states();
  std::size_t late = 0;
  for (const StateCopy& c : r.state_log) {
    if (c.tick > 20) {
      EXPECT_EQ(c.tick % 3, 0u) << c.tick;
      ++late;
    } else {
      EXPECT_EQ(c.tick % 10, 0u) << c.tick;
    }
  }
  EXPECT_GE(late, 2u * 9);  // ticks 21..45: 9 snapshots of 2 bodies, at least
}

TEST(ServerControl, UnknownCommandsAreRefusedAndRepeatedRequestsRunOnce) {
  ControlRig r(kUnknownAndRepeated);
  ASSERT_NO_FATAL_FAILURE(r.connect());
  for (int k = 0; k < 3; ++k) r.tick();

  // A command outside the enum never reaches the server: Cyclone checks enum values when it
  // serialises, so the client's write itself is refused (the server's "unknown command" reply is
  // unreachable over this IDL). The server is not disturbed and answers the next request.
  kudaku_SimControlRequest unknown{};
  std::snprintf(unknown.client_id, sizeof unknown.client_id, "%s", r.client_id.c_str());
  unknown.request_id = r.next_request_id + 1;  // never delivered, so the id stays free
  unknown.command = static_cast<kudaku_ControlCommand>(kudaku_CONTROL_SNAPSHOT + 1);
  EXPECT_EQ(r.requests->write(unknown), DDS_RETCODE_BAD_PARAMETER);
  kudaku_SimControlReply reply = r.request(kudaku_CONTROL_SET_PARAMETER, "no_such_command", "1");
  EXPECT_FALSE(reply.ok);
  EXPECT_NE(std::string(reply.message).find("unknown parameter"), std::string::npos) << reply.message;
  EXPECT_EQ(r.loop->generation(), 0u);
  EXPECT_EQ(r.loop->world().state().tick, 3u);

  // A reset, then the very same request again: answered with the first reply, not run again.
  const std::uint64_t id = r.send(kudaku_CONTROL_RESET);
  const kudaku_SimControlReply first = r.await_reply(id, "", 1, /*ticking=*/true);
  ASSERT_TRUE(first.ok) << first.message;
  EXPECT_EQ(first.generation, 1u);
  for (int k = 0; k < 7; ++k) r.tick();  // the world moves on
  r.send(kudaku_CONTROL_RESET, "", "", id);
  const kudaku_SimControlReply again = r.await_reply(id, "", 2);
  EXPECT_EQ(again.ok, first.ok);
  EXPECT_EQ(again.generation, first.generation);
  EXPECT_EQ(again.effective_tick, first.effective_tick);
  EXPECT_STREQ(again.message, first.message);
  EXPECT_EQ(r.loop->generation(), 1u);
  EXPECT_EQ(r.loop->world().state().tick, 7u);  // not reset a second time

  // An older request_id is refused; it does not make the server forget the newest one, so a
  // retry of that is still a duplicate.
  const std::size_t earlier = static_cast<std::size_t>(std::count_if(
      r.received.begin(), r.received.end(),
      [&](const kudaku_SimControlReply& x) { return x.request_id == id - 1; }));
  reply = r.await_reply(r.send(kudaku_CONTROL_RESET, "", "", id - 1), "", earlier + 1);
  EXPECT_FALSE(reply.ok);
  EXPECT_NE(std::string(reply.message).find("below"), std::string::npos) << reply.message;
  r.send(kudaku_CONTROL_RESET, "", "", id);
  const kudaku_SimControlReply third = r.await_reply(id, "", 3);
  EXPECT_TRUE(third.ok);
  EXPECT_EQ(third.generation, 1u);
  EXPECT_EQ(r.loop->generation(), 1u);
  EXPECT_EQ(r.loop->world().state().tick, 7u);

  // Request ids are per client: another client's id 1 is new.
  const kudaku_SimControlReply other =
      r.await_reply(r.send(kudaku_CONTROL_RESET, "", "", 1, "other"), "other", 1, true);
  EXPECT_TRUE(other.ok) << other.message;
  EXPECT_EQ(other.generation, 2u);
  // And the next new request of the first client runs.
  reply = r.await_reply(r.send(kudaku_CONTROL_RESET, "", "", id + 1), "", 1, true);
  EXPECT_TRUE(reply.ok) << reply.message;
  EXPECT_EQ(reply.generation, 3u);
}

TEST(ServerControl, RequestsQueuedInOneTickAreAllAnsweredInOrder) {
  ControlRig r(kBatched);
  ASSERT_NO_FATAL_FAILURE(r.connect());
  for (int k = 0; k < 4; ++k) r.tick();
  // Five requests of one client before the server looks, and one of another client.
  const std::uint64_t pause = r.send(kudaku_CONTROL_PAUSE);
  const std::uint64_t every = r.send(kudaku_CONTROL_SET_PARAMETER, "state_every", "5");
  const std::uint64_t bogus = r.send(kudaku_CONTROL_SET_PARAMETER, "nonsense", "1");
  const std::uint64_t reset = r.send(kudaku_CONTROL_RESET);
  r.send(kudaku_CONTROL_RESET, "", "", reset);  // a retry, queued behind the original
  r.send(kudaku_CONTROL_PAUSE, "", "", 1, "other");

  // Passes of at most control.max_requests_per_tick requests, with ticks between them.
  const kudaku_SimControlReply last = r.await_reply(reset, "", 2, true);
  r.await_reply(1, "other", 1, true);
  std::vector<std::uint64_t> order;
  std::vector<bool> ok;
  for (const kudaku_SimControlReply& x : r.received) {
    if (r.client_id != x.client_id) continue;
    order.push_back(x.request_id);
    ok.push_back(x.ok);
  }
  EXPECT_EQ(order, (std::vector<std::uint64_t>{pause, every, bogus, reset, reset}));
  EXPECT_EQ(ok, (std::vector<bool>{true, true, false, true, true}));
  EXPECT_EQ(last.generation, 1u);
  EXPECT_EQ(r.loop->generation(), 1u);  // reset once
  EXPECT_TRUE(r.loop->paused());
  // state_every took effect: resume and see a BodyState at tick 5 of the new generation.
  EXPECT_TRUE(r.request(kudaku_CONTROL_RESUME).ok);
  for (std::uint64_t t = 1; t <= 5; ++t) r.tick();
  const auto s = r.publish_states(5);
  EXPECT_EQ(s[0].generation, 1u);
}

TEST(ServerControl, BodyStateCarriesEveryMassAndTheSpringStates) {
  ControlRig r(kBodyState);
  ASSERT_NO_FATAL_FAILURE(r.connect());
  std::vector<std::uint32_t> topo_masses;
  ASSERT_EQ(r.late_topology(0, 2, &topo_masses).size(), 2u);

  auto check_against_world = [&](const std::vector<StateCopy>& got, std::uint64_t tick,
                                 std::uint32_t generation) {
    const core::World& w = r.loop->world();
    const core::Model& m = w.model();
    ASSERT_EQ(got.size(), m.bodies.size());
    std::size_t masses = 0;
    for (core::Index b = 0; b < m.bodies.size(); ++b) {
      const core::BodyInfo& info = m.bodies[b];
      const StateCopy& c = got[b];
      EXPECT_EQ(c.body_id, b);
      EXPECT_EQ(c.tick, tick);
      EXPECT_EQ(c.generation, generation);
      ASSERT_EQ(c.positions.size(), info.mass_count);
      ASSERT_EQ(c.spring_state.size(), info.spring_count);
      masses += c.positions.size();
      for (core::Index i = 0; i < info.mass_count; ++i) {
        const core::Vec3& p = w.state().position_m[info.first_mass + i];
        EXPECT_EQ(c.positions[i][0], static_cast<float>(p.x()));
        EXPECT_EQ(c.positions[i][1], static_cast<float>(p.y()));
        EXPECT_EQ(c.positions[i][2], static_cast<float>(p.z()));
      }
      std::size_t broken = 0, yielded = 0;
      for (core::Index i = 0; i < info.spring_count; ++i) {
        EXPECT_EQ(c.spring_state[i], expected_spring_state(w, info.first_spring + i)) << i;
        EXPECT_LE(c.spring_state[i], 2u);
        broken += c.spring_state[i] == kudaku_SPRING_BROKEN;
        yielded += c.spring_state[i] == kudaku_SPRING_YIELDED;
      }
      const core::BodyStats st = w.body_stats(b);
      EXPECT_EQ(broken, st.broken);
      EXPECT_LE(yielded, st.yielded);
      EXPECT_EQ(c.fragment_count, st.fragments);
      EXPECT_EQ(c.outcome, static_cast<std::uint8_t>(st.outcome));
    }
    EXPECT_EQ(masses, m.mass_count());
  };

  // The poke scene: every mass of both bodies, all springs elastic, one fragment each.
  for (std::uint64_t t = 1; t <= 20; ++t) {
    r.tick();
    if (t % 10 != 0) continue;
    const auto got = r.publish_states(t);
    ASSERT_NO_FATAL_FAILURE(check_against_world(got, t, 0));
    for (std::size_t b = 0; b < got.size(); ++b) {
      EXPECT_EQ(got[b].positions.size(), topo_masses.at(b));
      EXPECT_EQ(got[b].fragment_count, 1u);
      EXPECT_EQ(got[b].outcome, kudaku_OUTCOME_STABILITY);
      for (std::uint8_t s : got[b].spring_state) EXPECT_EQ(s, kudaku_SPRING_ELASTIC);
    }
  }

  // The smash drop: the ball hits the floor after about 8 ms and breaks up.
  ASSERT_TRUE(r.request(kudaku_CONTROL_LOAD_SCENE, "classes/smash").ok);
  std::size_t max_broken = 0, max_yielded = 0;
  std::uint32_t max_fragments = 0;
  for (std::uint64_t t = 1; t <= 200; ++t) {
    r.tick();
    if (t % 10 != 0) continue;
    const auto got = r.publish_states(t);
    ASSERT_NO_FATAL_FAILURE(check_against_world(got, t, 1));
    max_broken = std::max<std::size_t>(
        max_broken, std::count(got[0].spring_state.begin(), got[0].spring_state.end(), 2));
    max_yielded = std::max<std::size_t>(
        max_yielded, std::count(got[0].spring_state.begin(), got[0].spring_state.end(), 1));
    max_fragments = std::max(max_fragments, got[0].fragment_count);
  }
  EXPECT_GT(max_broken, 0u);
  EXPECT_GT(max_yielded + max_broken, 0u);
  EXPECT_GT(max_fragments, 1u);
  std::printf("smash after 200 ticks: %zu broken, %zu yielded, %u fragments, outcome %u\n",
              max_broken, max_yielded, max_fragments,
              static_cast<unsigned>(r.state_log.back().outcome));
  // Nothing of another generation or off the rate was published.
  for (const StateCopy& c : r.state_log) {
    EXPECT_EQ(c.tick % 10, 0u);
    EXPECT_LE(c.generation, 1u);
  }
}

TEST(ServerControl, SimProfileWindowsHavePlausiblePhaseTimes) {
  ControlRig r(kProfile, {"profile_every=20"});
  ASSERT_NO_FATAL_FAILURE(r.connect());
  // A falling ball: the implicit solve iterates and the floor contacts from about tick 8.
  ASSERT_TRUE(r.request(kudaku_CONTROL_LOAD_SCENE, "drop.yaml").ok);
  std::vector<kudaku_SimProfile> got;
  for (std::uint64_t window = 1; window <= 4; ++window) {
    for (int k = 0; k < 20; ++k) r.tick();
    // The window is handed over at its last tick; the worker (idle until now) publishes it.
    r.loop->start_worker();
    const dds_time_t deadline = dds_time() + kTimeout;
    while (got.size() < window) {
      take_each<kudaku_SimProfile>(r.profiles->handle(),
                                   [&](const kudaku_SimProfile& p) { got.push_back(p); });
      if (got.size() >= window) break;
      if (dds_time() > deadline) {
        ADD_FAILURE() << "no SimProfile for window " << window;
        break;
      }
      r.profiles->wait(DDS_MSECS(20));
    }
    r.loop->stop_worker();
    ASSERT_EQ(got.size(), window);
  }
  std::uint32_t cg_max = 0, pairs_max = 0;
  for (std::size_t i = 0; i < got.size(); ++i) {
    const kudaku_SimProfile& p = got[i];
    SCOPED_TRACE("window " + std::to_string(i + 1));
    EXPECT_EQ(p.end_tick, 20u * (i + 1));
    EXPECT_EQ(p.window_ticks, 20u);
    auto sane = [](const kudaku_DurationStats& d, const char* name) {
      EXPECT_GE(d.p50_ns, 0) << name;
      EXPECT_LE(d.p50_ns, d.p99_ns) << name;
      EXPECT_LE(d.p99_ns, d.max_ns) << name;
    };
    sane(p.step, "step");
    sane(p.forces, "forces");
    sane(p.solve, "solve");
    sane(p.integrate, "integrate");
    sane(p.contact, "contact");
    sane(p.plasticity, "plasticity");
    sane(p.fragments, "fragments");
    sane(p.dds_in, "dds_in");
    sane(p.dds_out, "dds_out");
    EXPECT_GT(p.step.p50_ns, 0);
    EXPECT_GT(p.dds_out.max_ns, 0);  // it wrote feedback and status every tick
    // Each phase is part of the step, tick by tick, so every order statistic is too.
    for (const kudaku_DurationStats* d :
         {&p.forces, &p.solve, &p.integrate, &p.contact, &p.plasticity, &p.fragments}) {
      EXPECT_LE(d->p50_ns, p.step.p50_ns);
      EXPECT_LE(d->p99_ns, p.step.p99_ns);
      EXPECT_LE(d->max_ns, p.step.max_ns);
    }
    EXPECT_GE(p.step.p50_ns, p.solve.p50_ns);
    EXPECT_LE(p.cg_iterations.p50, p.cg_iterations.p99);
    EXPECT_LE(p.cg_iterations.p99, p.cg_iterations.max);
    EXPECT_LE(p.contact_pairs.p50, p.contact_pairs.max);
    cg_max = std::max(cg_max, p.cg_iterations.max);
    pairs_max = std::max(pairs_max, p.contact_pairs.max);
  }
  // The default integrator, symplectic Euler (docs/model.md, "One step"), solves nothing: no CG
  // iterations; the ball is in contact by the last window.
  EXPECT_EQ(cg_max, 0u);
  EXPECT_GT(pairs_max, 0u);
  std::printf("window 4: step p50 %lld ns, solve p50 %lld ns, cg p50 %u, contact pairs p50 %u\n",
              static_cast<long long>(got[3].step.p50_ns), static_cast<long long>(got[3].solve.p50_ns),
              got[3].cg_iterations.p50, got[3].contact_pairs.p50);
}

// CONTROL_SNAPSHOT: the reply names the tick whose state the WorldSnapshot holds (the tick that
// carried the request out), requests of two clients that come while one is in flight are
// answered with the same snapshot, and that snapshot hashes to the SimStatus of its tick.
TEST(ServerControl, SnapshotIsAnsweredWithTheTickOfTheWorldSnapshot) {
  ControlRig r(kSnapshot, {"snapshot_every=0"});  // only on request
  ASSERT_NO_FATAL_FAILURE(r.connect());
  kd::Topic<kudaku_WorldSnapshot> topic(r.participant);
  kd::Reader<kudaku_WorldSnapshot> snapshots(topic, 4);
  std::map<std::uint64_t, std::uint64_t> hash_of_tick;
  for (int k = 0; k < 10; ++k) {
    const kudaku_SimStatus st = r.tick();
    hash_of_tick[st.tick] = st.state_hash;
  }
  const std::uint64_t a = r.send(kudaku_CONTROL_SNAPSHOT);
  const std::uint64_t b = r.send(kudaku_CONTROL_SNAPSHOT, "", "", 0, "other-client");
  std::vector<kudaku_SimControlReply> got;
  const dds_time_t deadline = dds_time() + kTimeout;
  while (got.size() < 2 && dds_time() < deadline) {
    r.loop->service_control();
    const kudaku_SimStatus st = r.tick();
    hash_of_tick[st.tick] = st.state_hash;
    r.collect_replies();
    got.clear();
    for (const kudaku_SimControlReply& rep : r.received)
      if ((r.client_id == rep.client_id && rep.request_id == a) ||
          (std::string("other-client") == rep.client_id && rep.request_id == b))
        got.push_back(rep);
  }
  ASSERT_EQ(got.size(), 2u) << "no reply to both SNAPSHOT requests";
  for (const kudaku_SimControlReply& rep : got) {
    EXPECT_TRUE(rep.ok) << rep.message;
    EXPECT_EQ(rep.effective_tick, got[0].effective_tick);
    EXPECT_NE(std::string(rep.message).find("tick " + std::to_string(rep.effective_tick)),
              std::string::npos) << rep.message;
  }
  const std::uint64_t tick = got[0].effective_tick;
  EXPECT_GT(tick, 10u);
  r.loop->start_worker();
  kd::Sample<kudaku_WorldSnapshot> s;
  bool arrived = false;
  const dds_time_t until = dds_time() + kTimeout;
  while (!arrived && dds_time() < until) {
    snapshots.wait(DDS_MSECS(50));
    arrived = snapshots.take_latest(*s) == 1;
  }
  r.loop->stop_worker();
  ASSERT_TRUE(arrived) << "no WorldSnapshot";
  const WorldSnapshotData d = decode_snapshot(*s);
  EXPECT_EQ(d.tick, tick);
  EXPECT_EQ(d.reason, kudaku_SNAPSHOT_REQUESTED);
  ASSERT_TRUE(hash_of_tick.count(tick));
  EXPECT_EQ(d.state_hash, hash_of_tick[tick]);
  EXPECT_EQ(r.loop->world_snapshots_handed_off(), 1u) << "one snapshot for both requests";
}

}  // namespace
}  // namespace kudaku::server
