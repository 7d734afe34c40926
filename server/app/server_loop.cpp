#include "app/server_loop.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cinttypes>
#include <cstring>

#include "app/control_plane.hpp"
#include "app/convert.hpp"
#include "common/state_hash.hpp"
#include "rt/periodic_clock.hpp"
#include "rt/sched.hpp"

// Optional hooks around every tick of run(), for a build that counts the tick thread's heap calls
// (tests/soak: kudaku-server-probed, used by scripts/soak.sh). Weak: the server has none.
extern "C" {
__attribute__((weak)) void kudaku_tick_probe_begin() noexcept;
__attribute__((weak)) void kudaku_tick_probe_end() noexcept;
__attribute__((weak)) void kudaku_tick_probe_counts(std::uint64_t* allocations,
                                                    std::uint64_t* frees) noexcept;
__attribute__((weak)) bool kudaku_tick_probe_since_mark(std::uint64_t* allocations,
                                                        std::uint64_t* frees) noexcept;
// The same around each round of the other long-lived threads' loops (ServerLoop::ProbedThread).
__attribute__((weak)) void kudaku_thread_probe_begin(int thread) noexcept;
__attribute__((weak)) void kudaku_thread_probe_end(int thread) noexcept;
__attribute__((weak)) void kudaku_thread_probe_counts(int thread, std::uint64_t* allocations,
                                                      std::uint64_t* frees) noexcept;
__attribute__((weak)) bool kudaku_thread_probe_since_mark(int thread, std::uint64_t* allocations,
                                                          std::uint64_t* frees) noexcept;
}

namespace kudaku::server {

static_assert(haptics::kFlagClamped == kudaku_TOOL_FLAG_CLAMPED);
static_assert(haptics::kFlagWatchdog == kudaku_TOOL_FLAG_WATCHDOG);
static_assert(haptics::kFlagRejectedInput == kudaku_TOOL_FLAG_REJECTED_INPUT);
static_assert(haptics::kFlagDisengaged == kudaku_TOOL_FLAG_DISENGAGED);
static_assert(haptics::kFlagRateLimited == kudaku_TOOL_FLAG_RATE_LIMITED);
static_assert(haptics::kFlagEngaging == kudaku_TOOL_FLAG_ENGAGING);
static_assert(haptics::kFlagHold == kudaku_TOOL_FLAG_HOLD);
static_assert(haptics::kFlagUnowned == kudaku_TOOL_FLAG_UNOWNED);
static_assert(haptics::kFlagForeignInput == kudaku_TOOL_FLAG_FOREIGN_INPUT);
// The 1 kHz types stay in Cyclone's pooled serialisation buffers (docs/protocol.md).
static_assert(sizeof(kudaku_ToolFeedback) <= 128);

namespace {

std::int64_t us_to_ns(double us) { return static_cast<std::int64_t>(us * 1000.0); }

}  // namespace

void ServerLoop::GuidSlot::write(std::uint64_t h, const std::uint8_t (&guid)[16]) noexcept {
  std::uint64_t hi_v = 0, lo_v = 0;
  std::memcpy(&hi_v, guid, 8);
  std::memcpy(&lo_v, guid + 8, 8);
  seq.fetch_add(1, std::memory_order_acq_rel);  // odd: being written
  handle.store(h, std::memory_order_relaxed);
  hi.store(hi_v, std::memory_order_relaxed);
  lo.store(lo_v, std::memory_order_relaxed);
  seq.fetch_add(1, std::memory_order_release);
}

bool ServerLoop::GuidSlot::read(std::uint64_t h, std::uint8_t (&out)[16]) const noexcept {
  const std::uint32_t s1 = seq.load(std::memory_order_acquire);
  if (s1 & 1u) return false;
  const std::uint64_t hd = handle.load(std::memory_order_relaxed);
  const std::uint64_t hi_v = hi.load(std::memory_order_relaxed);
  const std::uint64_t lo_v = lo.load(std::memory_order_relaxed);
  std::atomic_thread_fence(std::memory_order_acquire);
  if (seq.load(std::memory_order_relaxed) != s1 || hd != h) return false;
  std::memcpy(out, &hi_v, 8);
  std::memcpy(out + 8, &lo_v, 8);
  return true;
}

void ServerLoop::ProfileWindow::resize(std::size_t n) {
  for (auto* v : {&step, &forces, &solve, &integrate, &contact, &plasticity, &fragments, &dds_in,
                  &dds_out, &cg, &pairs})
    v->assign(n, 0);
  count = 0;
  ready = false;
}

ServerLoop::ServerLoop(const config::ServerConfig& config, const haptics::DeviceProfile& profile,
                       LoadedScene scene, const dds::Participant& participant)
    : config_(config),
      profile_(profile),
      current_(prepare_scene(std::move(scene), config, profile)),
      intake_(participant, static_cast<std::size_t>(config.dds.max_tools),
              static_cast<dds_duration_t>(config.dds.command_deadline_s * 1e9)),
      // The two topics the tick writes: pooled sertype, so dds_write never takes a buffer from
      // Cyclone's shared serdata pool (docs/safety.md, "Heap calls in the tick").
      fb_topic_(participant, dds::PooledSerdata{}),
      status_topic_(participant, dds::PooledSerdata{}),
      state_topic_(participant),
      profile_topic_(participant),
      input_topic_(participant),
      loop_stats_topic_(participant),
      world_snapshot_topic_(participant),
      surface_topic_(participant),
      fb_writer_(fb_topic_,
                 dds::Qos(dds::preset_qos(dds::QosPreset::kFeedback))
                     .deadline(static_cast<dds_duration_t>(config.dds.feedback_deadline_s * 1e9))),
      status_writer_(status_topic_),
      state_writer_(state_topic_),
      profile_writer_(profile_topic_),
      input_writer_(input_topic_),
      loop_stats_writer_(loop_stats_topic_),
      world_snapshot_writer_(world_snapshot_topic_),
      surface_writer_(surface_topic_),
      state_every_ticks_(config.state_every_ticks),
      tool_stats_(std::make_unique<std::array<SharedToolStats, CommandIntake::kMaxTools>>()),
      owner_guids_(std::make_unique<std::array<GuidSlot, CommandIntake::kMaxTools>>()),
      owner_gone_(std::make_unique<std::array<std::atomic<std::uint64_t>, CommandIntake::kMaxTools>>()),
      command_log_queue_(std::make_unique<rt::SpscQueue<CommandLogRecord, 16384>>()),
      input_queue_(std::make_unique<rt::SpscQueue<kudaku_ToolInput, 4096>>()),
      actions_(std::make_unique<rt::SpscQueue<ControlAction, 64>>()),
      acks_(std::make_unique<rt::SpscQueue<ControlAck, 64>>()),
      outputs_(std::make_unique<rt::SpscRing<TickOutputs, kOutputQueue>>()) {
  if (current_->tools.size() > intake_.max_tools())
    throw std::invalid_argument("the scene has " + std::to_string(current_->tools.size()) +
                                " tools, more than dds.max_tools = " +
                                std::to_string(intake_.max_tools()));
  intake_.set_tools(current_->tool_ids);
  window_.resize(static_cast<std::size_t>(config_.profile_every_ticks));
  handoff_window_.resize(window_.step.size());
  worker_window_.resize(window_.step.size());
  // Warm up the hot-path calls (first-use allocations inside Cyclone happen now, not on a tick).
  register_tool_instances(current_->tool_ids);
  control_ = std::make_unique<ControlPlane>(*this, participant, config_, profile_);
  control_->publish_scene(current_->scene, *current_->world, generation_);
  start_outputs();
}

ServerLoop::~ServerLoop() {
  stop_control();
  stop_worker();
  stop_output_thread();
  // Scenes the control plane handed over and the tick never took.
  ControlAction a;
  while (actions_->try_pop(a)) delete a.scene;
  if (swap_pending_) delete pending_swap_.scene;
  ControlAck k;
  while (acks_->try_pop(k)) delete k.retired;
}

void ServerLoop::register_tool_instances(const std::vector<std::uint32_t>& ids) {
  for (const std::uint32_t id : ids) {
    kudaku_ToolFeedback key{};
    key.tool_id = id;
    fb_writer_.register_instance(key);
    kudaku_ToolInput input_key{};
    input_key.tool_id = id;
    input_writer_.register_instance(input_key);
  }
}

void ServerLoop::open_command_log(std::FILE* file) {
  const LoadedScene& s = current_->scene;
  int rc = std::fprintf(file, "# kudaku-commands 1: the commanded pose of every tool before each step\n");
  rc = std::min(rc, std::fprintf(file, "scene %s\n", s.path.c_str()));
  for (const std::string& o : s.overrides) rc = std::min(rc, std::fprintf(file, "set %s\n", o.c_str()));
  rc = std::min(rc, std::fprintf(file, "tools %zu\n", current_->tools.size()));
  rc = std::min(rc, std::fprintf(file, "# tick tool engaged px py pz qw qx qy qz\n"));
  if (rc < 0 || std::fflush(file) != 0) {
    command_log_write_errors_.fetch_add(1);
    spdlog::error("command log: writing its header failed: {}", std::strerror(errno));
  }
  command_log_.store(file);
  if (!(generation_ == 0 && world().state().tick == 0))
    spdlog::warn("command log: opened after the first tick; it will not replay from tick 0");
  command_log_active_.store(true);
}

void ServerLoop::start_worker() {
  if (!snapshot_thread_.joinable()) {
    snapshot_stop_.store(false);
    snapshot_thread_ = std::thread([this] { snapshot_main(); });
  }
  if (worker_.joinable()) return;
  worker_stop_.store(false);
  worker_ = std::thread([this] { worker_main(); });
}

void ServerLoop::stop_worker() {
  if (snapshot_thread_.joinable()) {
    snapshot_stop_.store(true);
    snapshot_thread_.join();
    (void)publish_world_snapshot();  // one handed off at the last tick
  }
  if (!worker_.joinable()) return;
  worker_stop_.store(true);
  worker_.join();
  drain_logs();
  publish_tool_inputs();
}

void ServerLoop::start_control() { control_->start(); }
void ServerLoop::stop_control() {
  if (control_) control_->stop();
}
void ServerLoop::service_control() { control_->poll(); }

const ToolChannel* ServerLoop::tool(std::uint32_t tool_id) const {
  const std::vector<std::int32_t>& of = current_->channel_of_body;
  if (tool_id >= of.size() || of[tool_id] < 0) return nullptr;
  return &current_->tools[static_cast<std::size_t>(of[tool_id])];
}

std::uint64_t ServerLoop::rejected_commands() const {
  std::uint64_t n = intake_.unknown_dropped();
  for (std::size_t i = 0; i < current_->tools.size(); ++i) {
    const ToolChannel& t = current_->tools[i];
    n += t.rejected + t.foreign + intake_.foreign_dropped(static_cast<std::uint32_t>(i));
  }
  return n;
}

std::uint64_t ServerLoop::watchdog_events() const {
  std::uint64_t n = 0;
  for (const ToolChannel& t : current_->tools) n += t.shaper.watchdog_trips();
  return n;
}

bool ServerLoop::holding() const noexcept { return paused_ || faulted_ || swap_pending_; }

void ServerLoop::ack(const ControlAction& a, PreparedScene* retired) noexcept {
  ControlAck k;
  k.id = a.id;
  k.effective_tick = current_->world->state().tick;
  k.generation = generation_;
  k.retired = retired;
  // The queue holds 64 and the control plane has at most that many actions in flight.
  (void)acks_->try_push(k);
}

// ---- 1. Control actions ------------------------------------------------------------------------

void ServerLoop::apply_control_actions() noexcept {
  ControlAction a;
  for (int i = 0; i < kActionsPerTick && !swap_pending_ && actions_->try_pop(a); ++i) {
    switch (a.kind) {
      case ControlAction::Kind::kPause:
        paused_ = true;
        ack(a);
        break;
      case ControlAction::Kind::kResume:
        paused_ = false;
        ack(a);
        break;
      case ControlAction::Kind::kSwap:
        pending_swap_ = a;
        swap_pending_ = true;
        swap_wait_ticks_ = 0;
        break;
      case ControlAction::Kind::kSnapshot:
        // Answered when the copy is handed off (hand_off_world_snapshot); the control plane
        // has at most one in flight and answers every request that came meanwhile with it.
        world_snapshot_request_ = a;
        break;
    }
  }
  if (swap_pending_) (void)try_swap();
}

bool ServerLoop::try_swap() noexcept {
  // Hold first: every tool's output ramps to zero (hold_ramp ticks), then the new scene.
  bool quiet = true;
  for (const ToolChannel& t : current_->tools)
    quiet = quiet && t.shaper.last().force_n == haptics::Vec3{0, 0, 0} &&
            t.shaper.last().torque_nm == haptics::Vec3{0, 0, 0};
  ++swap_wait_ticks_;
  const auto hold_ticks =
      static_cast<std::uint64_t>(config_.safety.watchdog_ramp_s / config_.period_s) + 2;
  if (!quiet && swap_wait_ticks_ < hold_ticks + 1000) return false;  // rate limit: bounded too
  // The publisher and the snapshot thread read the scene under these locks; never wait for them.
  // A WorldCopy handed off and not yet taken would be lost with the old scene: wait for it.
  std::unique_lock<std::mutex> lock(snapshot_mutex_, std::try_to_lock);
  if (!lock.owns_lock()) return false;
  std::unique_lock<std::mutex> world_lock(world_snapshot_mutex_, std::try_to_lock);
  if (!world_lock.owns_lock() || current_->world_copy.ready) return false;
  std::unique_ptr<PreparedScene> next(pending_swap_.scene);
  for (ToolChannel& t : next->tools) {
    if (const ToolChannel* old = tool(t.tool_id); old != nullptr) {
      t.session.inherit(old->session);
      t.rejected = old->rejected;
      t.foreign = old->foreign;
    }
    t.session.new_world(t.session.target());
  }
  std::swap(current_, next);  // next now holds the old scene
  world_lock.unlock();
  lock.unlock();
  intake_.set_tools(current_->tool_ids);
  for (std::size_t i = 0; i < current_->tools.size(); ++i)
    intake_.set_owner(static_cast<std::uint32_t>(i), current_->tools[i].session.owner());
  ++generation_;
  faulted_ = false;
  swap_pending_ = false;
  swapped_ = true;  // this tick publishes the new scene's tick 0; the next one steps it
  window_.count = 0;  // a profile window never spans two scenes
  // The command log describes generation 0 only.
  if (command_log_active_.exchange(false))
    log_.push(rt::monotonic_ns(), rt::LogLevel::kWarn,
              "command log: stopped at the scene's rebuild (it covers generation 0 only)");
  ack(pending_swap_, next.release());
  return true;
}

// ---- 2. Take commands: intake, ownership, validation -----------------------------------------

void ServerLoop::take_commands() noexcept {
  for (std::size_t i = 0; i < current_->tools.size(); ++i) {
    ToolChannel& t = current_->tools[i];
    t.rejected_last = false;
    // The publisher saw the owner's writer unmatched: it left.
    const std::uint64_t gone = (*owner_gone_)[i].exchange(0, std::memory_order_relaxed);
    if (gone != 0 && gone == t.session.owner()) {
      t.session.writer_gone(gone);
      log_.push(rt::monotonic_ns(), rt::LogLevel::kInfo,
                "tool %" PRIu32 ": released (its owner's writer left)", t.tool_id);
    }
  }
  for (const CommandIntake::Entry& e : intake_.take()) {
    if (e.slot >= current_->tools.size()) continue;
    ToolChannel& t = current_->tools[e.slot];
    if (e.command == nullptr) {  // the writer left: if it owned the tool, the tool is free
      if (e.writer != 0 && e.writer == t.session.owner()) {
        t.session.writer_gone(e.writer);
        log_.push(rt::monotonic_ns(), rt::LogLevel::kInfo,
                  "tool %" PRIu32 ": released (its owner's writer left)", t.tool_id);
      }
      continue;
    }
    const kudaku_ToolCommand& c = *e.command;
    const haptics::Claim claim = t.session.classify(e.writer, c.engaged);
    if (claim == haptics::Claim::kForeign) {
      ++t.foreign;
      t.foreign_last = true;
      continue;
    }
    if (claim == haptics::Claim::kIgnored) continue;
    if (claim == haptics::Claim::kClaimed) t.validator.begin_session();
    haptics::Pose pose;
    const haptics::Verdict v = t.validator.check(c.seq, from_idl3(c.position),
                                                 from_idl4(c.orientation), loop_ticks_, pose);
    if (!haptics::accepted(v)) {
      ++t.rejected;
      t.rejected_last = true;
      if (claim == haptics::Claim::kClaimed) t.validator.begin_session();  // nothing claimed
      const std::uint64_t r = t.rejected;
      if ((r & (r - 1)) == 0)  // 1, 2, 4, 8, ...: visible, but never a flood
        log_.push(rt::monotonic_ns(), rt::LogLevel::kWarn,
                  "tool %" PRIu32 ": command seq %" PRIu64 " rejected (%s); %" PRIu64 " so far",
                  t.tool_id, c.seq, haptics::verdict_name(v), r);
      continue;
    }
    if (claim == haptics::Claim::kClaimed) {
      t.session.claim(e.writer);
      intake_.set_owner(e.slot, e.writer);
      log_.push(rt::monotonic_ns(), rt::LogLevel::kInfo,
                "tool %" PRIu32 ": claimed by writer %016" PRIx64 " (seq %" PRIu64 ")", t.tool_id,
                e.writer, c.seq);
    }
    if (v == haptics::Verdict::kJump) {
      log_.push(rt::monotonic_ns(), rt::LogLevel::kWarn,
                "tool %" PRIu32 ": jump at seq %" PRIu64 ": re-anchored, the force ramps in again",
                t.tool_id, c.seq);
    }
    t.session.command(pose, c.engaged, v == haptics::Verdict::kJump, loop_ticks_, c.client_time_ns);
    t.applied_seq = c.seq;
    t.applied_client_time_ns = c.client_time_ns;
  }
}

// ---- 3. Drive the tools: sessions -> the world's targets ----------------------------------------

void ServerLoop::drive_tools() noexcept {
  const bool hold = holding();
  for (std::size_t i = 0; i < current_->tools.size(); ++i) {
    ToolChannel& t = current_->tools[i];
    const std::uint64_t releases = t.session.releases();
    const double raw = current_->world->tool_wrench(t.tool).force_n.norm();
    t.out = t.session.advance(loop_ticks_, hold, raw);
    // The reception filter lets the owner through, or anyone while the tool is free.
    intake_.set_owner(static_cast<std::uint32_t>(i), t.session.owner());
    if (t.session.releases() != releases)
      log_.push(rt::monotonic_ns(), rt::LogLevel::kWarn,
                "tool %" PRIu32 ": released (its owner sent nothing valid for %.0f ms)", t.tool_id,
                (config_.safety.watchdog_timeout_s + config_.safety.watchdog_ramp_s) * 1e3);
    if (t.out.drive)
      current_->world->set_tool_target(t.tool, to_core(t.out.target.position_m),
                                       to_core(t.out.target.orientation));
  }
}

// ---- 4. Step the world ------------------------------------------------------------------------

void ServerLoop::step_world() noexcept {
  stepped_ = false;
  if (paused_ || faulted_ || swapped_) return;
  core::World& w = *current_->world;
  const core::State& st = w.state();
  if (command_log_active_.load(std::memory_order_relaxed)) {
    for (const ToolChannel& t : current_->tools) {
      CommandLogRecord r{st.tick, t.tool, static_cast<std::uint8_t>(t.out.output_on), {}, {}};
      to_idl(st.tool_target_position_m[t.tool], r.position);
      to_idl(st.tool_target_orientation[t.tool], r.orientation);
      command_log_queue_->try_push(r);
    }
  }
  const std::int64_t t0 = rt::monotonic_ns();
  try {
    w.step();
  } catch (...) {
    // Never through the loop: the world is held (zero force) until a reset or a load.
    faulted_ = true;
    ++step_exceptions_;
    log_.push(rt::monotonic_ns(), rt::LogLevel::kError,
              "the world's step threw at tick %" PRIu64 "; held until RESET or LOAD_SCENE", st.tick);
    return;
  }
  last_step_ns_ = rt::monotonic_ns() - t0;
  step_.record(last_step_ns_);
  stepped_ = true;
}

// ---- 5. Publish inputs: the exact input of this step (recording, kudaku-sim --verify) -----------

void ServerLoop::publish_inputs() noexcept {
  if (!stepped_) return;
  const core::State& st = current_->world->state();
  for (const ToolChannel& t : current_->tools) {
    kudaku_ToolInput in{};
    in.tool_id = t.tool_id;
    in.tick = st.tick;
    in.generation = generation_;
    in.applied_seq = t.applied_seq;
    to_idl(st.tool_target_position_m[t.tool], in.position);
    to_idl(st.tool_target_orientation[t.tool], in.orientation);
    in.engaged = t.out.output_on;
    // Written by the publisher, not here: with remote readers, Cyclone frees a ToolInput's
    // serialised copy on another thread, so written from the tick its buffers leave the tick's
    // share of Cyclone's serdata pool and every few writes allocate (measured: about one heap
    // call a tick in the soak). It is for recording and verification: a millisecond later is
    // fine. A full queue drops (counted).
    (void)input_queue_->try_push(in);
  }
}

// ---- 6. Feedback: shape each tool's wrench and write it -------------------------------------------

void ServerLoop::write_feedback() noexcept {
  const std::uint64_t tick = current_->world->state().tick;
  for (std::size_t i = 0; i < current_->tools.size(); ++i) {
    ToolChannel& t = current_->tools[i];
    const core::ToolWrench& w = current_->world->tool_wrench(t.tool);
    const std::uint64_t trips = t.shaper.watchdog_trips();
    const std::uint64_t age = t.session.ticks_since_command(loop_ticks_);
    const haptics::ShapeInput in{t.out.output_on, t.out.disengaged, age, t.out.gain};
    haptics::ShapedOutput out = t.shaper.shape(to_haptics(w.force_n), to_haptics(w.torque_nm), in);
    if (t.shaper.watchdog_trips() != trips)
      log_.push(rt::monotonic_ns(), rt::LogLevel::kWarn,
                "tool %" PRIu32 ": watchdog: no valid command for %" PRIu64 " ticks, ramping the "
                "force to zero", t.tool_id, age);
    out.flags |= t.out.flags;
    if (t.rejected_last) out.flags |= haptics::kFlagRejectedInput;
    // Foreign commands refused here or at reception since the last feedback.
    const std::uint64_t foreign = t.foreign + intake_.foreign_dropped(static_cast<std::uint32_t>(i));
    SharedToolStats& ts = (*tool_stats_)[i];
    if (t.foreign_last || foreign != ts.foreign.load(std::memory_order_relaxed))
      out.flags |= haptics::kFlagForeignInput;
    t.foreign_last = false;

    kudaku_ToolFeedback& fb = outputs_->back().feedback[i];
    fb.tool_id = t.tool_id;
    fb.tick = tick;
    fb.applied_seq = t.applied_seq;
    fb.applied_client_time_ns = t.applied_client_time_ns;
    to_idl(out.force_n, fb.force);
    to_idl(out.torque_nm, fb.torque);
    fb.contact_count = w.contacts;
    fb.flags = out.flags;
    const std::uint64_t owner = t.session.owner();
    if (owner == 0 || !(*owner_guids_)[i].read(owner, fb.owner)) std::memset(fb.owner, 0, sizeof fb.owner);
    fb.server_time_ns = 0;  // the output thread stamps it when it writes the sample

    ts.tool_id.store(t.tool_id, std::memory_order_relaxed);
    ts.owner.store(owner, std::memory_order_relaxed);
    ts.claims.store(t.session.claims(), std::memory_order_relaxed);
    ts.foreign.store(foreign, std::memory_order_relaxed);
    ts.rejected.store(t.rejected, std::memory_order_relaxed);
    ts.jumps.store(t.validator.count(haptics::Verdict::kJump), std::memory_order_relaxed);
    ts.watchdog_trips.store(t.shaper.watchdog_trips(), std::memory_order_relaxed);
    ts.releases.store(t.session.releases(), std::memory_order_relaxed);
  }
  shared_tool_count_.store(static_cast<std::uint32_t>(current_->tools.size()), std::memory_order_relaxed);
  outputs_->back().tools = static_cast<std::uint32_t>(current_->tools.size());
}

// ---- 7. Status --------------------------------------------------------------------------------

void ServerLoop::write_status(std::int64_t wake_lateness_ns) noexcept {
  const core::World& w = *current_->world;
  const std::uint64_t tick = w.state().tick;
  kudaku_SimStatus& s = status_;
  s.tick = tick;
  s.sim_time_ns = static_cast<std::int64_t>(tick) * static_cast<std::int64_t>(w.model().dt_s * 1e9 + 0.5);
  s.generation = generation_;
  s.run_state = loading_.load(std::memory_order_relaxed) || swap_pending_ ? kudaku_RUN_STATE_LOADING
                : paused_ || faulted_                                     ? kudaku_RUN_STATE_PAUSED
                                                                          : kudaku_RUN_STATE_RUNNING;
  s.state_hash = state_hash(w.state());
  s.step_compute_ns = stepped_ ? last_step_ns_ : 0;
  s.wake_lateness_ns = wake_lateness_ns;
  s.overruns = overruns_;
  s.rejected_commands = rejected_commands();
  s.watchdog_events = watchdog_events();
  s.server_time_ns = 0;  // stamped by the output thread
  outputs_->back().status = s;
}

// ---- 7b. Hand the feedback and the status to the output thread ------------------------------------
// The output thread writes them (dds_write); the tick never enters Cyclone's write path, whose
// freelists are shared with every thread and can make it allocate (docs/safety.md, "Heap calls
// in the tick"). Wait-free: the set joins a queue of kOutputQueue sets the output thread writes
// in order; when the queue is full (the thread that many ticks late) this tick's set is dropped
// (counted: outputs_dropped). The thread is woken (a futex wake, only if it sleeps).

void ServerLoop::hand_off_outputs() noexcept {
  TickOutputs& o = outputs_->back();
  const std::uint64_t seq = outputs_published_.load(std::memory_order_relaxed) + 1;
  o.seq = seq;
  o.handed_ns = rt::monotonic_ns();
  const std::uint64_t samples = static_cast<std::uint64_t>(o.tools) + 1;
  if (outputs_->publish())
    outputs_dropped_.fetch_add(samples, std::memory_order_relaxed);  // seq stays free for the next set
  else
    outputs_published_.store(seq, std::memory_order_release);
  outputs_bell_.ring();
}

// ---- 8. Hand off the snapshot: BodyState every N ticks, to the publisher ------------------------

void ServerLoop::hand_off_snapshot() noexcept {
  const core::World& w = *current_->world;
  const std::uint64_t tick = w.state().tick;
  const auto every = static_cast<std::uint64_t>(std::max(1, state_every_ticks_.load(std::memory_order_relaxed)));
  if (!stepped_ || tick % every != 0) return;
  // Copy into the publisher's buffer if it is free (never wait for it).
  std::unique_lock<std::mutex> lock(snapshot_mutex_, std::try_to_lock);
  if (!lock.owns_lock()) {
    ++snapshot_busy_;
    return;
  }
  Snapshot& snap = current_->snapshot;
  const core::State& st = w.state();
  const core::Model& m = w.model();
  std::copy(st.position_m.begin(), st.position_m.end(), snap.positions.begin());
  for (core::Index sp = 0; sp < m.spring_count(); ++sp) {
    snap.spring_state[sp] =
        !st.spring_connected[sp] ? kudaku_SPRING_BROKEN
        : st.spring_yield_ratio[sp] > m.spring_initial_yield_ratio[sp] ? kudaku_SPRING_YIELDED
                                                                      : kudaku_SPRING_ELASTIC;
  }
  // BodyState.outcome carries core::Outcome as it is: the IDL's OUTCOME_* follow its order.
  static_assert(static_cast<int>(core::Outcome::kStability) == kudaku_OUTCOME_STABILITY &&
                static_cast<int>(core::Outcome::kCrack) == kudaku_OUTCOME_CRACK &&
                static_cast<int>(core::Outcome::kCrush) == kudaku_OUTCOME_CRUSH &&
                static_cast<int>(core::Outcome::kDisunion) == kudaku_OUTCOME_DISUNION &&
                static_cast<int>(core::Outcome::kSmash) == kudaku_OUTCOME_SMASH &&
                static_cast<int>(core::Outcome::kDent) == kudaku_OUTCOME_DENT);
  for (core::Index b = 0; b < m.bodies.size(); ++b) {
    const core::BodyStats bs = w.body_stats(b);
    snap.fragments[b] = bs.fragments;
    snap.outcome[b] = static_cast<std::uint8_t>(bs.outcome);
  }
  snap.tick = tick;
  snap.generation = generation_;
  snap.ready = true;
}

// ---- 9. Hand off the world snapshot: the whole state, every snapshot_every and on request ------

void ServerLoop::hand_off_world_snapshot() noexcept {
  const core::World& w = *current_->world;
  const std::uint64_t tick = w.state().tick;
  const std::uint64_t every = current_->snapshot_every_ticks;
  if (stepped_ && every != 0 && tick % every == 0) world_snapshot_due_ = true;
  const bool requested = world_snapshot_request_.id != 0;
  if (!world_snapshot_due_ && !requested) return;
  // Copy into the snapshot thread's buffer if it is free and taken (never wait for it); else
  // this tick's state is not handed off and the next tick tries again.
  std::unique_lock<std::mutex> lock(world_snapshot_mutex_, std::try_to_lock);
  WorldCopy& copy = current_->world_copy;
  if (!lock.owns_lock() || copy.ready || !core::copy_state_into(w.state(), copy.state)) {
    ++world_snapshots_deferred_;
    return;
  }
  copy.generation = generation_;
  copy.reason = requested ? kudaku_SNAPSHOT_REQUESTED : kudaku_SNAPSHOT_PERIODIC;
  copy.ready = true;
  lock.unlock();
  ++world_snapshots_handed_off_;
  world_snapshot_due_ = false;
  if (requested) {
    ack(world_snapshot_request_);  // effective_tick: this tick, the snapshot's
    world_snapshot_request_ = ControlAction{};
  }
}

// ---- 10. Record the profile: phase timings, histograms, counters for the publisher ---------------

void ServerLoop::record_profile(const TickTimes& t, std::int64_t wake_lateness_ns) noexcept {
  const std::uint64_t tick = current_->world->state().tick;
  if (stepped_ && !window_.step.empty()) {
    const core::StepProfile& p = current_->world->profile();
    const std::size_t i = window_.count;
    window_.step[i] = last_step_ns_;
    window_.forces[i] = us_to_ns(p.forces_us);
    window_.solve[i] = us_to_ns(p.solve_us);
    window_.integrate[i] = us_to_ns(p.integrate_us);
    window_.contact[i] = us_to_ns(p.contact_us);
    window_.plasticity[i] = us_to_ns(p.plasticity_us);
    window_.fragments[i] = us_to_ns(p.fragments_us);
    window_.dds_in[i] = t.taken - t.start;
    window_.dds_out[i] = t.written - t.stepped;
    window_.cg[i] = p.cg_iterations;
    window_.pairs[i] = p.contact_pairs;
    window_.end_tick = tick;
    if (++window_.count == window_.step.size()) {
      std::unique_lock<std::mutex> lock(profile_mutex_, std::try_to_lock);
      if (lock.owns_lock() && !handoff_window_.ready) {
        std::swap(window_, handoff_window_);
        handoff_window_.ready = true;
      }
      window_.count = 0;
      window_.ready = false;
    }
  }
  ++loop_ticks_;
  lateness_.record(wake_lateness_ns);
  compute_.record(rt::monotonic_ns() - t.start);
  shared_loop_ticks_.store(loop_ticks_, std::memory_order_relaxed);
  shared_world_tick_.store(tick, std::memory_order_relaxed);
  shared_overruns_.store(overruns_, std::memory_order_relaxed);
  shared_skipped_slots_.store(skipped_slots_, std::memory_order_relaxed);
  shared_generation_.store(generation_, std::memory_order_relaxed);
  shared_snapshot_busy_.store(snapshot_busy_, std::memory_order_relaxed);
  shared_world_snapshots_deferred_.store(world_snapshots_deferred_, std::memory_order_relaxed);
}

// ---- The tick -------------------------------------------------------------------------------

void ServerLoop::tick(std::int64_t wake_lateness_ns) noexcept {
  TickTimes t;
  t.start = rt::monotonic_ns();
  swapped_ = false;
  apply_control_actions();
  take_commands();
  t.taken = rt::monotonic_ns();
  drive_tools();
  step_world();
  publish_inputs();
  t.stepped = rt::monotonic_ns();
  write_feedback();
  write_status(wake_lateness_ns);
  hand_off_outputs();
  t.written = rt::monotonic_ns();
  hand_off_snapshot();
  hand_off_world_snapshot();
  record_profile(t, wake_lateness_ns);
}

void ServerLoop::run(const std::atomic<bool>& stop, std::uint64_t max_ticks) {
  const auto period = static_cast<std::int64_t>(config_.period_s * 1e9 + 0.5);
  // The output thread on the tick's CPU, one priority level below it (when the tick is
  // SCHED_FIFO): it runs as soon as the tick sleeps and never preempts a tick. Not real-time, it
  // would run whenever the scheduler gets to it: then this thread writes each tick's outputs
  // itself, right after the tick (outside it: the tick is the same either way).
  if (output_thread_.joinable()) {
    if (const std::string w = rt::follow_calling_thread(output_thread_.native_handle(), 1); !w.empty())
      spdlog::warn("output thread: {}", w);
    if (!rt::is_real_time(output_thread_.native_handle())) {
      stop_output_thread();  // writes what is queued, in this thread
      outputs_inline_ = true;
      spdlog::info("not real-time: the tick's thread writes each tick's ToolFeedback and SimStatus "
                   "itself, after the tick (docs/safety.md, \"Heap calls in the tick\")");
    }
  }
  rt::PeriodicClock clock(period);
  clock.start(rt::monotonic_ns() + period);
  std::uint64_t ran = 0;
  while (!stop.load(std::memory_order_relaxed) && (max_ticks == 0 || ran < max_ticks)) {
    const rt::PeriodicClock::Wake w = clock.wait();
    if (clock.overruns() != overruns_) {
      overruns_ = clock.overruns();
      skipped_slots_ = clock.skipped_slots();
      if ((overruns_ & (overruns_ - 1)) == 0)
        log_.push(rt::monotonic_ns(), rt::LogLevel::kWarn,
                  "overrun: tick work ended after the next deadline; %" PRIu64
                  " overruns, %" PRIu64 " slots skipped so far", overruns_, skipped_slots_);
    }
    if (kudaku_tick_probe_begin != nullptr) kudaku_tick_probe_begin();
    tick(w.lateness_ns);
    if (kudaku_tick_probe_end != nullptr) kudaku_tick_probe_end();
    if (outputs_inline_) write_queued_outputs();  // counted as the output writes', not the tick's
    ++ran;
  }
}

bool ServerLoop::tick_heap_calls(std::uint64_t& allocations, std::uint64_t& frees) {
  if (kudaku_tick_probe_counts == nullptr) return false;
  kudaku_tick_probe_counts(&allocations, &frees);
  return true;
}

bool ServerLoop::tick_heap_calls_since_mark(std::uint64_t& allocations, std::uint64_t& frees) {
  return kudaku_tick_probe_since_mark != nullptr && kudaku_tick_probe_since_mark(&allocations, &frees);
}

void ServerLoop::probe_round_begin(ProbedThread thread) noexcept {
  if (kudaku_thread_probe_begin != nullptr) kudaku_thread_probe_begin(static_cast<int>(thread));
}

void ServerLoop::probe_round_end(ProbedThread thread) noexcept {
  if (kudaku_thread_probe_end != nullptr) kudaku_thread_probe_end(static_cast<int>(thread));
}

bool ServerLoop::thread_heap_calls(ProbedThread thread, std::uint64_t& allocations, std::uint64_t& frees) {
  if (kudaku_thread_probe_counts == nullptr) return false;
  kudaku_thread_probe_counts(static_cast<int>(thread), &allocations, &frees);
  return true;
}

bool ServerLoop::thread_heap_calls_since_mark(ProbedThread thread, std::uint64_t& allocations,
                                              std::uint64_t& frees) {
  return kudaku_thread_probe_since_mark != nullptr &&
         kudaku_thread_probe_since_mark(static_cast<int>(thread), &allocations, &frees);
}

void ServerLoop::stop_outputs() noexcept {
  const std::uint64_t tick = current_->world->state().tick;
  // The queued sets are written before this one anyway; waiting for them first leaves a free
  // slot, so the zero-force set is never the one dropped for a full queue.
  flush_outputs();
  TickOutputs& o = outputs_->back();
  for (std::size_t i = 0; i < current_->tools.size(); ++i) {
    ToolChannel& t = current_->tools[i];
    t.shaper.reset();
    kudaku_ToolFeedback& fb = o.feedback[i];
    std::memset(&fb, 0, sizeof fb);
    fb.tool_id = t.tool_id;
    fb.tick = tick;
    fb.applied_seq = t.applied_seq;
    fb.applied_client_time_ns = t.applied_client_time_ns;
    fb.flags = haptics::kFlagHold;
  }
  o.tools = static_cast<std::uint32_t>(current_->tools.size());
  status_.run_state = kudaku_RUN_STATE_STOPPING;
  o.status = status_;
  hand_off_outputs();
  if (!flush_outputs())
    spdlog::error("the output thread did not write the final zero-force ToolFeedback within 1 s");
}

}  // namespace kudaku::server
