#include "app/server_loop.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cinttypes>
#include <cstring>
#include <ctime>

#include "common/state_hash.hpp"
#include "config/scene_loader.hpp"
#include "rt/periodic_clock.hpp"
#include "rt/sched.hpp"

namespace kudaku::server {

static_assert(haptics::kFlagClamped == kudaku_TOOL_FLAG_CLAMPED);
static_assert(haptics::kFlagWatchdog == kudaku_TOOL_FLAG_WATCHDOG);
static_assert(haptics::kFlagRejectedInput == kudaku_TOOL_FLAG_REJECTED_INPUT);
static_assert(haptics::kFlagDisengaged == kudaku_TOOL_FLAG_DISENGAGED);
static_assert(haptics::kFlagRateLimited == kudaku_TOOL_FLAG_RATE_LIMITED);

namespace {

std::string number_text(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

template <std::size_t N>
void copy_text(char (&dst)[N], const std::string& src) {
  std::snprintf(dst, N, "%s", src.c_str());
}

std::int64_t us_to_ns(double us) { return static_cast<std::int64_t>(us * 1000.0); }

kudaku_DurationStats duration_stats(std::vector<std::int64_t>& v, std::size_t n) {
  kudaku_DurationStats s{};
  if (n == 0) return s;
  std::sort(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(n));
  auto at = [&](double q) {
    std::size_t r = static_cast<std::size_t>(q * static_cast<double>(n) + 0.999999);
    r = std::clamp<std::size_t>(r, 1, n);
    return v[r - 1];
  };
  s.p50_ns = at(0.5);
  s.p99_ns = at(0.99);
  s.max_ns = v[n - 1];
  return s;
}

kudaku_CountStats count_stats(std::vector<std::int64_t>& v, std::size_t n) {
  const kudaku_DurationStats d = duration_stats(v, n);
  return {static_cast<std::uint32_t>(d.p50_ns), static_cast<std::uint32_t>(d.p99_ns),
          static_cast<std::uint32_t>(d.max_ns)};
}

haptics::ValidatorConfig validator_config(const config::ServerConfig& c,
                                          const haptics::DeviceProfile& p) {
  haptics::ValidatorConfig v;
  v.quaternion_tolerance = c.safety.quaternion_tolerance;
  v.workspace_min_m = c.safety.workspace_min_m;
  v.workspace_max_m = c.safety.workspace_max_m;
  v.max_speed_m_per_s = p.max_tool_speed_m_per_s;
  v.speed_policy =
      c.safety.speed_policy == "reject" ? haptics::SpeedPolicy::kReject : haptics::SpeedPolicy::kLimit;
  v.tick_s = c.period_s;
  return v;
}

spdlog::level::level_enum spd_level(rt::LogLevel l) {
  switch (l) {
    case rt::LogLevel::kTrace: return spdlog::level::trace;
    case rt::LogLevel::kDebug: return spdlog::level::debug;
    case rt::LogLevel::kInfo: return spdlog::level::info;
    case rt::LogLevel::kWarn: return spdlog::level::warn;
    case rt::LogLevel::kError: return spdlog::level::err;
  }
  return spdlog::level::info;
}

}  // namespace

haptics::DeviceProfile make_profile(const config::DeviceConfig& d) {
  haptics::DeviceProfile p = haptics::builtin_profile(d.profile).value_or(haptics::DeviceProfile{});
  if (d.max_force_n >= 0) p.max_force_n = d.max_force_n;
  if (d.max_torque_nm >= 0) p.max_torque_nm = d.max_torque_nm;
  if (d.coupling_stiffness_n_per_m >= 0) p.coupling_stiffness_n_per_m = d.coupling_stiffness_n_per_m;
  if (d.coupling_damping_ns_per_m >= 0) p.coupling_damping_ns_per_m = d.coupling_damping_ns_per_m;
  if (d.max_force_rate_n_per_s >= 0) p.max_force_rate_n_per_s = d.max_force_rate_n_per_s;
  if (d.max_tool_speed_m_per_s >= 0) p.max_tool_speed_m_per_s = d.max_tool_speed_m_per_s;
  return p;
}

LoadedScene load_scene_for_device(const std::string& path,
                                  const std::vector<std::string>& user_overrides,
                                  const haptics::DeviceProfile& profile) {
  LoadedScene s;
  s.path = path;
  s.yaml = config::read_text_file(path);  // once: SceneInfo carries exactly what was loaded
  const core::SceneDesc plain = config::load_scene_string(s.yaml, path, user_overrides);
  for (const core::BodyDesc& b : plain.bodies) {
    if (!b.tool.enabled) continue;
    s.overrides.push_back("bodies." + b.name + ".tool.stiffness=" +
                          number_text(profile.coupling_stiffness_n_per_m));
    s.overrides.push_back("bodies." + b.name + ".tool.damping=" +
                          number_text(profile.coupling_damping_ns_per_m));
  }
  // The user's overrides last: they win.
  s.overrides.insert(s.overrides.end(), user_overrides.begin(), user_overrides.end());
  s.desc = config::load_scene_string(s.yaml, path, s.overrides);
  return s;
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
      cmd_topic_(participant),
      fb_topic_(participant),
      status_topic_(participant),
      topo_topic_(participant),
      state_topic_(participant),
      profile_topic_(participant),
      req_topic_(participant),
      reply_topic_(participant),
      scene_topic_(participant),
      input_topic_(participant),
      loop_stats_topic_(participant),
      cmd_reader_(cmd_topic_,
                  dds::Qos(dds::preset_qos(dds::QosPreset::kCommand))
                      .deadline(static_cast<dds_duration_t>(config.dds.command_deadline_s * 1e9)),
                  static_cast<std::size_t>(config.dds.max_tools)),
      fb_writer_(fb_topic_,
                 dds::Qos(dds::preset_qos(dds::QosPreset::kFeedback))
                     .deadline(static_cast<dds_duration_t>(config.dds.feedback_deadline_s * 1e9))),
      status_writer_(status_topic_),
      topo_writer_(topo_topic_),
      state_writer_(state_topic_),
      profile_writer_(profile_topic_),
      req_reader_(req_topic_, 16),
      reply_writer_(reply_topic_),
      scene_writer_(scene_topic_),
      input_writer_(input_topic_),
      loop_stats_writer_(loop_stats_topic_),
      command_log_queue_(std::make_unique<rt::SpscQueue<CommandLogRecord, 16384>>()) {
  build(std::move(scene));
  window_.resize(static_cast<std::size_t>(config_.profile_every_ticks));
  handoff_window_.resize(window_.step.size());
  worker_window_.resize(window_.step.size());
  publish_topology();
  publish_scene_info();
  // Warm up the hot-path calls (first-use allocations inside Cyclone happen now, not on a tick):
  // register every feedback and tool-input instance and take once.
  for (const ToolChannel& t : tools_) {
    kudaku_ToolFeedback key{};
    key.tool_id = t.tool_id;
    fb_writer_.register_instance(key);
    kudaku_ToolInput input_key{};
    input_key.tool_id = t.tool_id;
    input_writer_.register_instance(input_key);
  }
  (void)cmd_reader_.take_latest_per_key();
}

ServerLoop::~ServerLoop() {
  stop_worker();
}

void ServerLoop::build(LoadedScene scene) {
  // The worker reads the model and the snapshot buffers under this lock.
  std::lock_guard<std::mutex> lock(snapshot_mutex_);
  scene_ = std::move(scene);
  core::WorldOptions wo;
  wo.threads = config_.rt.step_threads;
  // The step's helper threads are part of the tick: they get its priority (not its CPU: they
  // are there to use another one).
  const int priority = config_.rt.priority;
  wo.on_worker_start = [priority] {
    rt::set_thread_name("kudaku-step");
    if (priority > 0) (void)rt::set_fifo_priority(priority);
  };
  world_ = std::make_unique<core::World>(scene_.desc, wo);
  const core::Model& m = world_->model();
  tools_.clear();
  channel_of_body_.assign(m.bodies.size(), -1);
  haptics::ShaperConfig sc;
  sc.tick_s = config_.period_s;
  sc.watchdog_timeout_s = config_.safety.watchdog_timeout_s;
  sc.watchdog_ramp_s = config_.safety.watchdog_ramp_s;
  for (core::Index k = 0; k < m.tools.size(); ++k) {
    haptics::Pose initial;
    const core::Vec3& p = world_->state().tool_target_position_m[k];
    const core::Quat& q = world_->state().tool_target_orientation[k];
    initial.position_m = {p.x(), p.y(), p.z()};
    initial.orientation = {q.w(), q.x(), q.y(), q.z()};
    tools_.push_back(ToolChannel{k, m.tools[k].body,
                                 haptics::CommandValidator(validator_config(config_, profile_), initial),
                                 haptics::OutputShaper(profile_, sc)});
    channel_of_body_[m.tools[k].body] = static_cast<std::int32_t>(tools_.size() - 1);
  }
  for (Snapshot* s : {&snapshot_, &worker_snapshot_}) {
    s->positions.assign(m.mass_count(), core::Vec3::Zero());
    s->spring_state.assign(m.spring_count(), 0);
    s->fragments.assign(m.bodies.size(), 0);
    s->outcome.assign(m.bodies.size(), 0);
    s->ready = false;
  }
  state_samples_.resize(m.bodies.size());
  for (core::Index b = 0; b < m.bodies.size(); ++b) {
    kudaku_BodyState& s = state_samples_[b].get();
    s.body_id = b;
    dds::resize(s.positions, m.bodies[b].mass_count);
    dds::resize(s.spring_state, m.bodies[b].spring_count);
  }
}

void ServerLoop::open_command_log(std::FILE* file) {
  std::fprintf(file, "# kudaku-commands 1: the commanded pose of every tool before each step\n");
  std::fprintf(file, "scene %s\n", scene_.path.c_str());
  for (const std::string& o : scene_.overrides) std::fprintf(file, "set %s\n", o.c_str());
  std::fprintf(file, "tools %zu\n", tools_.size());
  std::fprintf(file, "# tick tool engaged px py pz qw qx qy qz\n");
  std::fflush(file);
  command_log_.store(file);
  command_log_active_.store(generation_ == 0 && world_->state().tick == 0);
  if (!command_log_active_.load())
    spdlog::warn("command log: opened after the first tick; it will not replay from tick 0");
  command_log_active_.store(true);
}

void ServerLoop::start_worker() {
  if (worker_.joinable()) return;
  worker_stop_.store(false);
  worker_ = std::thread([this] { worker_main(); });
}

void ServerLoop::stop_worker() {
  if (!worker_.joinable()) return;
  worker_stop_.store(true);
  worker_.join();
  drain_logs();
}

std::uint64_t ServerLoop::rejected_commands() const {
  std::uint64_t n = unknown_tool_commands_;
  for (const ToolChannel& t : tools_) n += t.validator.rejected();
  return n;
}

std::uint64_t ServerLoop::watchdog_events() const {
  std::uint64_t n = 0;
  for (const ToolChannel& t : tools_) n += t.shaper.watchdog_trips();
  return n;
}

void ServerLoop::take_commands() noexcept {
  const dds_return_t n = cmd_reader_.take_latest_per_key();
  if (n < 0) {
    ++take_failures_;
    return;
  }
  for (kudaku_ToolCommand& c : cmd_reader_.latest()) {
    const std::int32_t ch =
        c.tool_id < channel_of_body_.size() ? channel_of_body_[c.tool_id] : -1;
    if (ch < 0) {
      ++unknown_tool_commands_;
      if (unknown_tool_commands_ <= 3)
        log_.push(rt::monotonic_ns(), rt::LogLevel::kWarn,
                  "ToolCommand for tool_id %" PRIu32 ", which is not a tool of this scene", c.tool_id);
      continue;
    }
    ToolChannel& t = tools_[static_cast<std::size_t>(ch)];
    haptics::Pose pose;
    const haptics::Vec3 p{c.position[0], c.position[1], c.position[2]};
    const haptics::Quat4 q{c.orientation[0], c.orientation[1], c.orientation[2], c.orientation[3]};
    haptics::Verdict v = t.validator.check(c.seq, p, q, loop_ticks_, pose);
    // A client that restarts counts seq from 1 again: accept that once its tool has gone silent
    // long enough for the watchdog to have ramped the output to zero.
    if (v == haptics::Verdict::kRejectedStale && t.has_command &&
        static_cast<double>(loop_ticks_ - t.last_valid_loop_tick) * config_.period_s >
            config_.safety.watchdog_timeout_s + config_.safety.watchdog_ramp_s) {
      t.validator.reset_seq();
      v = t.validator.check(c.seq, p, q, loop_ticks_, pose);
    }
    if (!haptics::accepted(v)) {
      t.rejected_last = true;
      const std::uint64_t r = t.validator.rejected();
      if ((r & (r - 1)) == 0)  // 1, 2, 4, 8, ...: visible, but never a flood
        log_.push(rt::monotonic_ns(), rt::LogLevel::kWarn,
                  "tool %" PRIu32 ": command seq %" PRIu64 " rejected (%s); %" PRIu64 " so far",
                  t.tool_id, c.seq, haptics::verdict_name(v), r);
      continue;
    }
    t.rejected_last = false;
    t.has_command = true;
    t.engaged = c.engaged;
    t.applied_seq = c.seq;
    t.applied_client_time_ns = c.client_time_ns;
    t.last_valid_loop_tick = loop_ticks_;
    world_->set_tool_target(
        t.tool, core::Vec3(pose.position_m[0], pose.position_m[1], pose.position_m[2]),
        core::Quat(pose.orientation[0], pose.orientation[1], pose.orientation[2],
                   pose.orientation[3]));
  }
}

void ServerLoop::tick(std::int64_t wake_lateness_ns) noexcept {
  const std::int64_t t_start = rt::monotonic_ns();
  take_commands();
  const std::int64_t t_taken = rt::monotonic_ns();

  if (!paused_) {
    const core::State& st = world_->state();
    if (command_log_active_.load(std::memory_order_relaxed)) {
      for (const ToolChannel& t : tools_) {
        const core::Vec3& p = st.tool_target_position_m[t.tool];
        const core::Quat& q = st.tool_target_orientation[t.tool];
        command_log_queue_->try_push(CommandLogRecord{
            st.tick, t.tool, static_cast<std::uint8_t>(t.engaged), {p.x(), p.y(), p.z()},
            {q.w(), q.x(), q.y(), q.z()}});
      }
    }
    const std::int64_t t0 = rt::monotonic_ns();
    world_->step();
    last_step_ns_ = rt::monotonic_ns() - t0;
    step_.record(last_step_ns_);
    // The exact input of this step, for recording and offline verification (kudaku-sim
    // --verify): the target pose of every tool, as the world used it.
    for (const ToolChannel& t : tools_) {
      const core::Vec3& p = st.tool_target_position_m[t.tool];
      const core::Quat& q = st.tool_target_orientation[t.tool];
      kudaku_ToolInput& in = input_;
      in.tool_id = t.tool_id;
      in.tick = st.tick;
      in.generation = generation_;
      in.applied_seq = t.applied_seq;
      in.position[0] = p.x();
      in.position[1] = p.y();
      in.position[2] = p.z();
      in.orientation[0] = q.w();
      in.orientation[1] = q.x();
      in.orientation[2] = q.y();
      in.orientation[3] = q.z();
      in.engaged = t.engaged;
      if (input_writer_.write(in) != DDS_RETCODE_OK) ++write_failures_;
    }
  }
  const std::int64_t t_stepped = rt::monotonic_ns();
  const std::uint64_t tick = world_->state().tick;

  // Feedback of every tool.
  for (ToolChannel& t : tools_) {
    const core::ToolWrench& w = world_->tool_wrench(t.tool);
    const std::uint64_t age = loop_ticks_ - t.last_valid_loop_tick;
    const std::uint64_t trips = t.shaper.watchdog_trips();
    haptics::ShapedOutput out = t.shaper.shape(
        {w.force_n.x(), w.force_n.y(), w.force_n.z()},
        {w.torque_nm.x(), w.torque_nm.y(), w.torque_nm.z()}, t.has_command && t.engaged, age);
    if (t.shaper.watchdog_trips() != trips)
      log_.push(rt::monotonic_ns(), rt::LogLevel::kWarn,
                "tool %" PRIu32 ": watchdog: no valid command for %" PRIu64 " ticks, ramping the "
                "force to zero", t.tool_id, age);
    if (t.rejected_last) out.flags |= haptics::kFlagRejectedInput;
    kudaku_ToolFeedback& fb = feedback_;
    fb.tool_id = t.tool_id;
    fb.tick = tick;
    fb.applied_seq = t.applied_seq;
    fb.applied_client_time_ns = t.applied_client_time_ns;
    for (int i = 0; i < 3; ++i) {
      fb.force[i] = out.force_n[static_cast<std::size_t>(i)];
      fb.torque[i] = out.torque_nm[static_cast<std::size_t>(i)];
    }
    fb.contact_count = w.contacts;
    fb.flags = out.flags;
    fb.server_time_ns = rt::monotonic_ns();
    if (fb_writer_.write(fb) != DDS_RETCODE_OK) ++write_failures_;
  }

  kudaku_SimStatus& s = status_;
  s.tick = tick;
  s.sim_time_ns = static_cast<std::int64_t>(tick) * static_cast<std::int64_t>(world_->model().dt_s * 1e9 + 0.5);
  s.generation = generation_;
  s.run_state = paused_ ? kudaku_RUN_STATE_PAUSED : kudaku_RUN_STATE_RUNNING;
  s.state_hash = state_hash(world_->state());
  s.step_compute_ns = paused_ ? 0 : last_step_ns_;
  s.wake_lateness_ns = wake_lateness_ns;
  s.overruns = overruns_;
  s.rejected_commands = rejected_commands();
  s.watchdog_events = watchdog_events();
  s.server_time_ns = rt::monotonic_ns();
  if (status_writer_.write(s) != DDS_RETCODE_OK) ++write_failures_;
  const std::int64_t t_written = rt::monotonic_ns();

  // BodyState every N ticks: copy into the worker's buffer if it is free (never wait for it).
  if (!paused_ && tick % static_cast<std::uint64_t>(config_.state_every_ticks) == 0) {
    std::unique_lock<std::mutex> lock(snapshot_mutex_, std::try_to_lock);
    if (lock.owns_lock()) {
      const core::State& st = world_->state();
      const core::Model& m = world_->model();
      std::copy(st.position_m.begin(), st.position_m.end(), snapshot_.positions.begin());
      for (core::Index sp = 0; sp < m.spring_count(); ++sp) {
        snapshot_.spring_state[sp] =
            !st.spring_connected[sp] ? kudaku_SPRING_BROKEN
            : st.spring_yield_ratio[sp] > m.spring_initial_yield_ratio[sp] ? kudaku_SPRING_YIELDED
                                                                          : kudaku_SPRING_ELASTIC;
      }
      for (core::Index b = 0; b < m.bodies.size(); ++b) {
        const core::BodyStats bs = world_->body_stats(b);
        snapshot_.fragments[b] = bs.fragments;
        snapshot_.outcome[b] = static_cast<std::uint8_t>(bs.outcome);
      }
      snapshot_.tick = tick;
      snapshot_.generation = generation_;
      snapshot_.ready = true;
    } else {
      ++snapshot_busy_;
    }
  }

  // Per-phase profile window, handed over when full.
  if (!paused_ && !window_.step.empty()) {
    const core::StepProfile& p = world_->profile();
    const std::size_t i = window_.count;
    window_.step[i] = last_step_ns_;
    window_.forces[i] = us_to_ns(p.forces_us);
    window_.solve[i] = us_to_ns(p.solve_us);
    window_.integrate[i] = us_to_ns(p.integrate_us);
    window_.contact[i] = us_to_ns(p.contact_us);
    window_.plasticity[i] = us_to_ns(p.plasticity_us);
    window_.fragments[i] = us_to_ns(p.fragments_us);
    window_.dds_in[i] = t_taken - t_start;
    window_.dds_out[i] = t_written - t_stepped;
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
  compute_.record(rt::monotonic_ns() - t_start);
  shared_loop_ticks_.store(loop_ticks_, std::memory_order_relaxed);
  shared_world_tick_.store(tick, std::memory_order_relaxed);
  shared_overruns_.store(overruns_, std::memory_order_relaxed);
  shared_skipped_slots_.store(skipped_slots_, std::memory_order_relaxed);
  shared_generation_.store(generation_, std::memory_order_relaxed);
}

void ServerLoop::run(const std::atomic<bool>& stop, std::uint64_t max_ticks) {
  const auto period = static_cast<std::int64_t>(config_.period_s * 1e9 + 0.5);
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
    tick(w.lateness_ns);
    ++ran;
    service_control();
  }
}

void ServerLoop::publish_topology() {
  const core::Model& m = world_->model();
  for (core::Index b = 0; b < m.bodies.size(); ++b) {
    const core::BodyInfo& info = m.bodies[b];
    dds::Sample<kudaku_BodyTopology> s;
    s->body_id = b;
    s->generation = generation_;
    s->name = dds_string_dup(m.body_names[b].c_str());
    s->is_tool = m.tool_of_body[b] >= 0;
    s->mass_count = info.mass_count;
    s->spacing = scene_.desc.bodies[b].spacing_m;
    dds::resize(s->springs, info.spring_count);
    dds::resize(s->rest_lengths, info.spring_count);
    for (core::Index i = 0; i < info.spring_count; ++i) {
      const core::Index sp = info.first_spring + i;
      s->springs._buffer[i] = {m.spring_a[sp] - info.first_mass, m.spring_b[sp] - info.first_mass};
      s->rest_lengths._buffer[i] = m.spring_params[sp].rest_m;
    }
    dds::check(topo_writer_.write(*s), "dds_write", "kudaku/BodyTopology");
  }
  // Bodies of an earlier, larger scene: dispose so late joiners do not receive them.
  for (core::Index b = static_cast<core::Index>(m.bodies.size()); b < published_bodies_; ++b) {
    kudaku_BodyTopology key{};
    key.body_id = b;
    (void)topo_writer_.dispose(key);
  }
  published_bodies_ = static_cast<std::uint32_t>(m.bodies.size());
}

void ServerLoop::announce_stopping() {
  status_.run_state = kudaku_RUN_STATE_STOPPING;
  status_.server_time_ns = rt::monotonic_ns();
  (void)status_writer_.write(status_);
}

void ServerLoop::write_reply(const kudaku_SimControlRequest& req, bool ok,
                             const std::string& message, bool remember) {
  const std::uint64_t effective_tick = ok ? world_->state().tick : 0;
  if (remember) {  // the answer a retry of this request gets
    ClientRecord& rec = clients_[req.client_id];
    rec.request_id = req.request_id;
    rec.ok = ok;
    rec.effective_tick = effective_tick;
    rec.generation = generation_;
    rec.message = message;
  }
  kudaku_SimControlReply r{};
  copy_text(r.client_id, req.client_id);
  r.request_id = req.request_id;
  r.ok = ok;
  r.effective_tick = effective_tick;
  r.generation = generation_;
  copy_text(r.message, message);
  (void)reply_writer_.write(r);
  if (ok)
    spdlog::info("control from {}: request {}: {}", req.client_id, req.request_id, message);
  else
    spdlog::warn("control from {}: request {} refused: {}", req.client_id, req.request_id, message);
}

void ServerLoop::service_control() {
  // Every request, not only the newest per client: a client may queue several (up to the
  // control preset's depth) between two calls, and each must be carried out and answered, in
  // the order it sent them. dds_take returns an instance's (a client's) samples oldest first.
  // The type is fixed-size (bounded strings inline), so it is taken into stack samples.
  constexpr std::size_t kBatch = 16;
  kudaku_SimControlRequest batch[kBatch]{};
  void* ptrs[kBatch];
  dds_sample_info_t infos[kBatch];
  for (std::size_t i = 0; i < kBatch; ++i) ptrs[i] = &batch[i];
  for (;;) {
    const dds_return_t n = dds_take(req_reader_.handle(), ptrs, infos, kBatch, kBatch);
    if (n <= 0) return;
    for (dds_return_t i = 0; i < n; ++i)
      if (infos[i].valid_data) handle_request(batch[i]);  // else a client left: nothing to do
    if (static_cast<std::size_t>(n) < kBatch) return;
  }
}

void ServerLoop::handle_request(const kudaku_SimControlRequest& req) {
  const std::string client(req.client_id);
  if (const auto it = clients_.find(client); it != clients_.end()) {
    const ClientRecord& rec = it->second;
    if (req.request_id == rec.request_id) {  // a retry: answer again, do not run it twice
      kudaku_SimControlReply r{};
      copy_text(r.client_id, client);
      r.request_id = rec.request_id;
      r.ok = rec.ok;
      r.effective_tick = rec.effective_tick;
      r.generation = rec.generation;
      copy_text(r.message, rec.message);
      (void)reply_writer_.write(r);
      return;
    }
    if (req.request_id < rec.request_id) {
      // Not remembered: the record must keep the newest request, or a retry of that one
      // would look new and run a second time.
      write_reply(req, false,
                  "request_id " + std::to_string(req.request_id) + " is below the last one seen (" +
                      std::to_string(rec.request_id) + ")",
                  /*remember=*/false);
      return;
    }
  }
  auto stop_command_log = [&] {
    if (command_log_active_.exchange(false))
      spdlog::warn("command log: stopped at the scene's rebuild (it covers generation {} only)",
                   generation_);
  };
  switch (req.command) {
    case kudaku_CONTROL_PAUSE:
      paused_ = true;
      write_reply(req, true, "paused");
      break;
    case kudaku_CONTROL_RESUME:
      paused_ = false;
      write_reply(req, true, "running");
      break;
    case kudaku_CONTROL_RESET:
    case kudaku_CONTROL_LOAD_SCENE: {
      const bool load = req.command == kudaku_CONTROL_LOAD_SCENE;
      LoadedScene next;
      try {
        if (load) {
          if (req.argument[0] == '\0') {
            write_reply(req, false, "LOAD_SCENE needs a scene file path as its argument");
            break;
          }
          next = load_scene_for_device(req.argument, {}, profile_);
        } else {
          next = scene_;
        }
      } catch (const std::exception& e) {
        write_reply(req, false, e.what());
        break;
      }
      stop_command_log();
      build(std::move(next));
      ++generation_;
      publish_topology();
      publish_scene_info();
      write_reply(req, true,
                  (load ? "loaded " + scene_.path : std::string("reset")) + ", generation " +
                      std::to_string(generation_));
      break;
    }
    case kudaku_CONTROL_SET_PARAMETER: {
      const std::string name(req.argument);
      const std::string value(req.value);
      if (name == "state_every") {
        char* end = nullptr;
        const long v = std::strtol(value.c_str(), &end, 10);
        if (end == value.c_str() || *end != '\0' || v < 1 || v > 100000) {
          write_reply(req, false, "state_every = '" + value + "': an integer in [1, 100000]");
        } else {
          config_.state_every_ticks = static_cast<int>(v);
          write_reply(req, true, "state_every = " + std::to_string(v));
        }
      } else if (name == "log_level") {
        const auto lvl = spdlog::level::from_str(value);
        if (lvl == spdlog::level::off && value != "off") {
          write_reply(req, false, "log_level = '" + value + "': trace, debug, info, warn, error");
        } else {
          spdlog::set_level(lvl);
          write_reply(req, true, "log_level = " + value);
        }
      } else {
        write_reply(req, false, "unknown parameter '" + name + "'; settable: state_every, log_level");
      }
      break;
    }
    default:
      write_reply(req, false, "unknown command " + std::to_string(static_cast<int>(req.command)));
  }
}

void ServerLoop::drain_logs() {
  rt::LogRecord r;
  while (log_.pop(r)) spdlog::log(spd_level(r.level), "{}", r.text);
  std::FILE* f = command_log_.load();
  CommandLogRecord c;
  bool wrote = false;
  while (command_log_queue_->try_pop(c)) {
    if (f == nullptr) continue;
    std::fprintf(f, "%" PRIu64 " %" PRIu32 " %u %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n",
                 c.tick, c.tool, static_cast<unsigned>(c.engaged), c.position[0], c.position[1],
                 c.position[2], c.orientation[0], c.orientation[1], c.orientation[2],
                 c.orientation[3]);
    wrote = true;
  }
  if (wrote) std::fflush(f);
  static std::uint64_t reported_drops = 0;
  if (command_log_queue_->dropped() != reported_drops) {
    reported_drops = command_log_queue_->dropped();
    spdlog::error("command log: {} records dropped (queue full); the log cannot replay this run",
                  reported_drops);
    if (f != nullptr) std::fprintf(f, "# dropped %" PRIu64 "\n", reported_drops);
  }
}

void ServerLoop::publish_snapshot(const Snapshot& s) {
  const core::Model& m = world_->model();
  for (core::Index b = 0; b < m.bodies.size() && b < state_samples_.size(); ++b) {
    const core::BodyInfo& info = m.bodies[b];
    kudaku_BodyState& out = state_samples_[b].get();
    out.body_id = b;
    out.tick = s.tick;
    out.generation = s.generation;
    dds::resize(out.positions, info.mass_count);
    dds::resize(out.spring_state, info.spring_count);
    for (core::Index i = 0; i < info.mass_count; ++i) {
      const core::Vec3& p = s.positions[info.first_mass + i];
      out.positions._buffer[i] = {static_cast<float>(p.x()), static_cast<float>(p.y()),
                                  static_cast<float>(p.z())};
    }
    std::memcpy(out.spring_state._buffer, s.spring_state.data() + info.first_spring,
                info.spring_count);
    out.fragment_count = s.fragments[b];
    out.outcome = s.outcome[b];
    if (state_writer_.write(out) != DDS_RETCODE_OK)
      spdlog::debug("BodyState write failed for body {}", b);
  }
}

void ServerLoop::publish_profile(const ProfileWindow& cw) {
  ProfileWindow& w = const_cast<ProfileWindow&>(cw);  // sorted in place: the worker's copy
  const std::size_t n = w.count;
  kudaku_SimProfile p{};
  p.end_tick = w.end_tick;
  p.window_ticks = static_cast<std::uint32_t>(n);
  p.step = duration_stats(w.step, n);
  p.forces = duration_stats(w.forces, n);
  p.solve = duration_stats(w.solve, n);
  p.integrate = duration_stats(w.integrate, n);
  p.contact = duration_stats(w.contact, n);
  p.plasticity = duration_stats(w.plasticity, n);
  p.fragments = duration_stats(w.fragments, n);
  p.dds_in = duration_stats(w.dds_in, n);
  p.dds_out = duration_stats(w.dds_out, n);
  p.cg_iterations = count_stats(w.cg, n);
  p.contact_pairs = count_stats(w.pairs, n);
  (void)profile_writer_.write(p);
}

void ServerLoop::publish_scene_info() {
  dds::Sample<kudaku_SceneInfo> info;
  info->generation = generation_;
  info->protocol_version = kudaku_PROTOCOL_VERSION;
  info->server_version = dds_string_dup(KUDAKU_VERSION);
  info->scene_path = dds_string_dup(scene_.path.c_str());
  info->scene_yaml = dds_string_dup(scene_.yaml.c_str());
  dds::resize(info->overrides, static_cast<std::uint32_t>(scene_.overrides.size()));
  for (std::size_t i = 0; i < scene_.overrides.size(); ++i)
    info->overrides._buffer[i] = dds_string_dup(scene_.overrides[i].c_str());
  info->dt = world_->model().dt_s;
  dds::check(scene_writer_.write(*info), "dds_write", "kudaku/SceneInfo");
}

namespace {

void fill_histogram(kudaku_DurationHistogram& out, const rt::Histogram& h) {
  out.count = h.count();
  out.mean_ns = static_cast<std::int64_t>(h.mean());
  out.p50_ns = h.percentile(0.5);
  out.p90_ns = h.percentile(0.9);
  out.p99_ns = h.percentile(0.99);
  out.p999_ns = h.percentile(0.999);
  out.max_ns = h.max();
  std::uint32_t n = 0;
  for (int b = 0; b < rt::Histogram::kBuckets; ++b)
    if (h.bucket_count(b) != 0) ++n;
  dds::resize(out.bucket_upper_ns, n);
  dds::resize(out.bucket_count, n);
  std::uint32_t i = 0;
  for (int b = 0; b < rt::Histogram::kBuckets && i < n; ++b) {
    const std::uint64_t c = h.bucket_count(b);
    if (c == 0) continue;
    out.bucket_upper_ns._buffer[i] = rt::Histogram::bucket_upper(b);
    out.bucket_count._buffer[i] = c;
    ++i;
  }
  // The tick keeps recording meanwhile: a bucket that filled after the counting pass is left
  // for the next message (i == n always; counts never drop).
  out.bucket_upper_ns._length = out.bucket_count._length = i;
}

}  // namespace

void ServerLoop::publish_loop_stats() {
  kudaku_LoopStats& s = loop_stats_.get();
  s.loop_ticks = shared_loop_ticks_.load(std::memory_order_relaxed);
  s.world_tick = shared_world_tick_.load(std::memory_order_relaxed);
  s.generation = shared_generation_.load(std::memory_order_relaxed);
  s.period_ns = static_cast<std::int64_t>(config_.period_s * 1e9 + 0.5);
  s.overruns = shared_overruns_.load(std::memory_order_relaxed);
  s.skipped_slots = shared_skipped_slots_.load(std::memory_order_relaxed);
  fill_histogram(s.wake_lateness, lateness_);
  fill_histogram(s.tick_compute, compute_);
  fill_histogram(s.step_compute, step_);
  if (loop_stats_writer_.write(s) != DDS_RETCODE_OK) spdlog::debug("LoopStats write failed");
}

void ServerLoop::worker_main() {
  std::int64_t next_stats_ns = rt::monotonic_ns() + 1'000'000'000;
  while (!worker_stop_.load()) {
    drain_logs();
    if (rt::monotonic_ns() >= next_stats_ns) {
      publish_loop_stats();
      next_stats_ns += 1'000'000'000;
    }
    {
      std::lock_guard<std::mutex> lock(snapshot_mutex_);
      if (snapshot_.ready) {
        std::swap(snapshot_, worker_snapshot_);  // swaps buffers, no copy and no allocation
        snapshot_.ready = false;
        // Publish under the lock: build() may resize the samples between ticks.
        publish_snapshot(worker_snapshot_);
        worker_snapshot_.ready = false;
      }
    }
    {
      std::lock_guard<std::mutex> lock(profile_mutex_);
      if (handoff_window_.ready) {
        std::swap(handoff_window_, worker_window_);
        handoff_window_.ready = false;
        handoff_window_.count = 0;
      }
    }
    if (worker_window_.ready) {
      publish_profile(worker_window_);
      worker_window_.ready = false;
      worker_window_.count = 0;
    }
    timespec ts{0, 1'000'000};  // 1 ms: a non-real-time thread may sleep relatively
    nanosleep(&ts, nullptr);
  }
}

namespace {

// One line of counts per range, the ranges a haptic loop is judged by: "  label  <10 us: n | ...".
std::string histogram_line(const char* label, const rt::Histogram& h) {
  static constexpr std::int64_t kEdgesUs[] = {10, 20, 50, 100, 200, 500, 1000, 2000, 5000};
  constexpr std::size_t kRanges = std::size(kEdgesUs) + 1;
  std::uint64_t counts[kRanges] = {};
  for (int b = 0; b < rt::Histogram::kBuckets; ++b) {
    const std::uint64_t c = h.bucket_count(b);
    if (c == 0) continue;
    const std::int64_t upper = rt::Histogram::bucket_upper(b);
    std::size_t r = 0;
    while (r < std::size(kEdgesUs) && upper > kEdgesUs[r] * 1000) ++r;
    counts[r] += c;
  }
  std::string line = std::string("  ") + label + " [us]:";
  for (std::size_t r = 0; r < kRanges; ++r) {
    char cell[64];
    if (r == 0)
      std::snprintf(cell, sizeof cell, " <%lld: %llu", static_cast<long long>(kEdgesUs[0]),
                    static_cast<unsigned long long>(counts[r]));
    else if (r == kRanges - 1)
      std::snprintf(cell, sizeof cell, " | >%lld: %llu",
                    static_cast<long long>(kEdgesUs[r - 1]),
                    static_cast<unsigned long long>(counts[r]));
    else
      std::snprintf(cell, sizeof cell, " | %lld-%lld: %llu",
                    static_cast<long long>(kEdgesUs[r - 1]), static_cast<long long>(kEdgesUs[r]),
                    static_cast<unsigned long long>(counts[r]));
    line += cell;
  }
  return line;
}

}  // namespace

std::string ServerLoop::summary() const {
  char buf[1024];
  auto us = [](std::int64_t ns) { return static_cast<double>(ns) / 1000.0; };
  std::snprintf(
      buf, sizeof buf,
      "%" PRIu64 " ticks (world tick %" PRIu64 ", generation %" PRIu32 ")\n"
      "  wake lateness: p50 %.1f us, p90 %.1f us, p99 %.1f us, p99.9 %.1f us, max %.1f us\n"
      "  tick compute:  p50 %.1f us, p90 %.1f us, p99 %.1f us, p99.9 %.1f us, max %.1f us\n"
      "  step compute:  p50 %.1f us, p90 %.1f us, p99 %.1f us, p99.9 %.1f us, max %.1f us\n"
      "  overruns %" PRIu64 " (%" PRIu64 " slots skipped), rejected commands %" PRIu64
      ", watchdog events %" PRIu64 ", write failures %" PRIu64 ", log records dropped %" PRIu64
      "\n",
      loop_ticks_, world_->state().tick, generation_, us(lateness_.percentile(0.5)),
      us(lateness_.percentile(0.9)), us(lateness_.percentile(0.99)),
      us(lateness_.percentile(0.999)), us(lateness_.max()), us(compute_.percentile(0.5)),
      us(compute_.percentile(0.9)), us(compute_.percentile(0.99)),
      us(compute_.percentile(0.999)), us(compute_.max()), us(step_.percentile(0.5)),
      us(step_.percentile(0.9)), us(step_.percentile(0.99)), us(step_.percentile(0.999)),
      us(step_.max()), overruns_, skipped_slots_, rejected_commands(), watchdog_events(),
      write_failures_, log_.dropped());
  return buf + histogram_line("wake lateness", lateness_) + "\n" +
         histogram_line("tick compute ", compute_) + "\n" + histogram_line("step compute ", step_);
}

}  // namespace kudaku::server
