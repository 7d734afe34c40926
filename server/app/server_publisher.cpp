// ServerLoop's publisher thread (SCHED_OTHER, never the tick): BodyState and SimProfile from the
// tick's hand-offs, LoopStats once a second, the owners' GUIDs for ToolFeedback, the tick's log
// queue into spdlog and the command-log queue into its file; the snapshot thread (WorldSnapshot
// from the tick's WorldCopy); and the shutdown summary.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cinttypes>
#include <cstring>
#include <ctime>
#include <utility>

#include "app/control_plane.hpp"
#include "app/server_loop.hpp"
#include "app/world_snapshot.hpp"
#include "rt/periodic_clock.hpp"
#include "rt/sched.hpp"

namespace kudaku::server {

namespace {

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

void ServerLoop::drain_logs() {
  rt::LogRecord r;
  while (log_.pop(r)) spdlog::log(spd_level(r.level), "{}", r.text);
  std::FILE* f = command_log_.load();
  CommandLogRecord c;
  bool wrote = false, failed = false;
  while (command_log_queue_->try_pop(c)) {
    if (f == nullptr) continue;
    if (std::fprintf(f, "%" PRIu64 " %" PRIu32 " %u %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n",
                     c.tick, c.tool, static_cast<unsigned>(c.engaged), c.position[0], c.position[1],
                     c.position[2], c.orientation[0], c.orientation[1], c.orientation[2],
                     c.orientation[3]) < 0)
      failed = true;
    wrote = true;
  }
  if (wrote && std::fflush(f) != 0) failed = true;
  if (failed) {
    const int err = errno;
    const std::uint64_t n = command_log_write_errors_.fetch_add(1) + 1;
    if ((n & (n - 1)) == 0)  // 1, 2, 4, ...
      spdlog::error("command log: write failed ({}); {} failed writes so far: the log cannot "
                    "replay this run",
                    std::strerror(err), n);
    std::clearerr(f);
  }
  if (command_log_queue_->dropped() != command_log_reported_drops_) {
    command_log_reported_drops_ = command_log_queue_->dropped();
    spdlog::error("command log: {} records dropped (queue full); the log cannot replay this run",
                  command_log_reported_drops_);
    if (f != nullptr) std::fprintf(f, "# dropped %" PRIu64 "\n", command_log_reported_drops_);
  }
}

void ServerLoop::publish_tool_inputs() {
  kudaku_ToolInput in;
  while (input_queue_->try_pop(in))
    if (input_writer_.write(in) != DDS_RETCODE_OK) spdlog::debug("ToolInput write failed");
}

void ServerLoop::publish_snapshot(const Snapshot& s) {
  const core::Model& m = current_->world->model();
  std::vector<dds::Sample<kudaku_BodyState>>& samples = current_->state_samples;
  for (core::Index b = 0; b < m.bodies.size() && b < samples.size(); ++b) {
    const core::BodyInfo& info = m.bodies[b];
    kudaku_BodyState& out = samples[b].get();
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

void ServerLoop::publish_surfaces(const Snapshot& s) {
  // Off the tick: the surface follows from the hand-off's spring states (app/surface_feed.hpp).
  SurfaceFeed& feed = *current_->surface_feed;
  std::vector<dds::Sample<kudaku_BodySurface>>& samples = current_->surface_samples;
  const auto bodies = static_cast<std::uint32_t>(feed.body_count());
  // A new generation with fewer bodies: the old ones' surfaces go (late joiners get none).
  if (s.generation != surface_generation_) {
    for (std::uint32_t b = bodies; b < surface_bodies_; ++b) {
      kudaku_BodySurface key{};
      key.body_id = b;
      (void)surface_writer_.dispose(key);
    }
    surface_bodies_ = std::min(surface_bodies_, bodies);
    surface_generation_ = s.generation;
  }
  for (core::Index b = 0; b < bodies && b < samples.size(); ++b) {
    if (!feed.update(b, s.spring_state)) continue;
    kudaku_BodySurface& out = samples[b].get();
    feed.fill(b, s.generation, s.tick, out);
    if (surface_writer_.write(out) != DDS_RETCODE_OK) {
      feed.lost(b);
      spdlog::warn("BodySurface write failed for body {} (revision {})", b, out.revision);
    }
    surface_bodies_ = std::max(surface_bodies_, static_cast<std::uint32_t>(b + 1));
  }
}

void ServerLoop::publish_profile(ProfileWindow& w) {  // sorted in place: the publisher's copy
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

void ServerLoop::resolve_owner_guids() {
  const std::uint32_t n = shared_tool_count_.load(std::memory_order_relaxed);
  if (n == 0) return;
  // Which writers are matched now: an owner that is not has left (its participant went away
  // while another writer kept the instance alive, so no unregister notice reached the tick).
  std::array<dds_instance_handle_t, 1024> matched{};
  const dds_return_t m = dds_get_matched_publications(intake_.reader(), matched.data(), matched.size());
  for (std::uint32_t i = 0; i < n && i < CommandIntake::kMaxTools; ++i) {
    const std::uint64_t owner = (*tool_stats_)[i].owner.load(std::memory_order_relaxed);
    if (owner == 0) continue;
    if (m >= 0 && static_cast<std::size_t>(m) <= matched.size() &&
        std::find(matched.begin(), matched.begin() + m, owner) == matched.begin() + m) {
      (*owner_gone_)[i].store(owner, std::memory_order_relaxed);
      continue;
    }
    GuidSlot& slot = (*owner_guids_)[i];
    if (slot.handle.load(std::memory_order_relaxed) == owner) continue;
    // The writer's GUID from its publication handle (allocates: here, not on the tick).
    dds_builtintopic_endpoint_t* ep = dds_get_matched_publication_data(intake_.reader(), owner);
    if (ep == nullptr) continue;  // not matched (any more): try again next round
    std::uint8_t guid[16];
    std::memcpy(guid, ep->key.v, 16);
    dds_builtintopic_free_endpoint(ep);
    slot.write(owner, guid);
  }
}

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
  const std::uint32_t tools =
      std::min<std::uint32_t>(shared_tool_count_.load(std::memory_order_relaxed),
                              static_cast<std::uint32_t>(CommandIntake::kMaxTools));
  for (auto* q : {&s.tool_claims, &s.tool_foreign_commands, &s.tool_rejected_commands,
                  &s.tool_jumps, &s.tool_watchdog_trips, &s.tool_releases})
    dds::resize(*q, tools);
  dds::resize(s.tool_ids, tools);
  dds::resize(s.tool_owners, tools * 16);
  for (std::uint32_t i = 0; i < tools; ++i) {
    const SharedToolStats& t = (*tool_stats_)[i];
    s.tool_ids._buffer[i] = t.tool_id.load(std::memory_order_relaxed);
    std::uint8_t owner_guid[16] = {};
    const std::uint64_t owner = t.owner.load(std::memory_order_relaxed);
    if (owner != 0) (void)(*owner_guids_)[i].read(owner, owner_guid);
    std::memcpy(s.tool_owners._buffer + 16 * i, owner_guid, 16);
    s.tool_claims._buffer[i] = t.claims.load(std::memory_order_relaxed);
    s.tool_foreign_commands._buffer[i] = t.foreign.load(std::memory_order_relaxed);
    s.tool_rejected_commands._buffer[i] = t.rejected.load(std::memory_order_relaxed);
    s.tool_jumps._buffer[i] = t.jumps.load(std::memory_order_relaxed);
    s.tool_watchdog_trips._buffer[i] = t.watchdog_trips.load(std::memory_order_relaxed);
    s.tool_releases._buffer[i] = t.releases.load(std::memory_order_relaxed);
  }
  const CommandIntake::Counters ic = intake_.counters();
  const ControlPlane::Counters cc = control_->counters();
  kudaku_DropCounts& d = s.drops;
  d.unknown_tool_commands = ic.unknown_tool;
  d.command_samples_rejected = ic.samples_rejected;
  d.control_samples_rejected = cc.samples_rejected;
  d.control_requests_refused = cc.refused_busy;
  d.control_clients_evicted = cc.clients_evicted;
  d.log_records_dropped = log_.dropped();
  d.command_log_records_dropped = command_log_queue_->dropped();
  d.command_log_write_errors = command_log_write_errors_.load(std::memory_order_relaxed);
  d.snapshots_skipped = shared_snapshot_busy_.load(std::memory_order_relaxed);
  d.write_failures = write_failures() + cc.write_failures;
  d.take_failures = ic.take_failures;
  d.tool_inputs_dropped = input_queue_->dropped();
  d.world_snapshots_deferred = shared_world_snapshots_deferred_.load(std::memory_order_relaxed);
  d.world_snapshot_write_failures = world_snapshot_write_failures_.load(std::memory_order_relaxed);
  if (loop_stats_writer_.write(s) != DDS_RETCODE_OK) spdlog::debug("LoopStats write failed");
}

void ServerLoop::worker_main() noexcept {
  rt::set_thread_name("kudaku-publish");
  std::int64_t next_stats_ns = rt::monotonic_ns() + 1'000'000'000;
  while (!worker_stop_.load()) {
    probe_round_begin(ProbedThread::kPublisher);
    try {
      drain_logs();
      publish_tool_inputs();
      resolve_owner_guids();
      // The command samples the tick has read of instances whose writers left: taken here, so
      // their buffers and instances are freed on this thread, never the tick's.
      (void)intake_.release_read();
      if (rt::monotonic_ns() >= next_stats_ns) {
        publish_loop_stats();
        next_stats_ns += 1'000'000'000;
      }
      {
        std::lock_guard<std::mutex> lock(snapshot_mutex_);
        if (current_->snapshot.ready) {
          // Swaps buffers, no copy and no allocation; published under the lock, which also
          // keeps the scene from being swapped meanwhile.
          std::swap(current_->snapshot, current_->worker_snapshot);
          current_->snapshot.ready = false;
          publish_snapshot(current_->worker_snapshot);
          publish_surfaces(current_->worker_snapshot);
          current_->worker_snapshot.ready = false;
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
    } catch (const std::exception& e) {
      spdlog::error("publisher: {} (goes on)", e.what());
    } catch (...) {
      spdlog::error("publisher: unknown exception (goes on)");
    }
    probe_round_end(ProbedThread::kPublisher);
    timespec ts{0, 1'000'000};  // 1 ms: a non-real-time thread may sleep relatively
    nanosleep(&ts, nullptr);
  }
}

bool ServerLoop::publish_world_snapshot() {
  // Copied out under the lock (the tick meanwhile defers a snapshot by a tick), encoded and
  // written after it: a reliable write that waits for a slow reader holds up nothing else.
  core::State state;
  SnapshotScene scene;
  std::uint32_t generation = 0;
  std::uint8_t reason = 0;
  {
    std::lock_guard<std::mutex> lock(world_snapshot_mutex_);
    WorldCopy& copy = current_->world_copy;
    if (!copy.ready) return false;
    state = copy.state;
    generation = copy.generation;
    reason = copy.reason;
    scene.path = current_->scene.path;
    scene.yaml = current_->scene.yaml;
    scene.overrides = current_->scene.overrides;
    scene.dt = current_->world->model().dt_s;
    copy.ready = false;
  }
  scene.server_version = KUDAKU_VERSION;
  scene.protocol_version = kudaku_PROTOCOL_VERSION;
  dds::Sample<kudaku_WorldSnapshot> sample;
  encode_snapshot(state, generation, reason, scene, sample);
  const std::int64_t t0 = rt::monotonic_ns();
  const dds_return_t rc = world_snapshot_writer_.write(*sample);
  if (rc != DDS_RETCODE_OK) {
    const std::uint64_t n = world_snapshot_write_failures_.fetch_add(1) + 1;
    if ((n & (n - 1)) == 0)
      spdlog::warn("WorldSnapshot of tick {} not written ({}); {} failed so far", state.tick,
                   dds_strretcode(rc), n);
    return true;
  }
  world_snapshots_written_.fetch_add(1);
  spdlog::debug("WorldSnapshot of tick {} (generation {}, {}): {} fields, written in {:.1f} ms",
                state.tick, generation, reason == kudaku_SNAPSHOT_REQUESTED ? "requested" : "periodic",
                sample->fields._length, static_cast<double>(rt::monotonic_ns() - t0) / 1e6);
  return true;
}

void ServerLoop::snapshot_main() noexcept {
  rt::set_thread_name("kudaku-snapshot");
  while (!snapshot_stop_.load()) {
    try {
      (void)publish_world_snapshot();
    } catch (const std::exception& e) {
      world_snapshot_write_failures_.fetch_add(1);
      spdlog::error("snapshot thread: {} (the snapshot is dropped; goes on)", e.what());
    } catch (...) {
      world_snapshot_write_failures_.fetch_add(1);
      spdlog::error("snapshot thread: unknown exception (the snapshot is dropped; goes on)");
    }
    timespec ts{0, 1'000'000};  // 1 ms: a non-real-time thread may sleep relatively
    nanosleep(&ts, nullptr);
  }
}

std::string ServerLoop::summary() const {
  char buf[1400];
  auto us = [](std::int64_t ns) { return static_cast<double>(ns) / 1000.0; };
  std::uint64_t foreign = 0, claims = 0, jumps = 0;
  for (std::size_t i = 0; i < current_->tools.size(); ++i) {
    const ToolChannel& t = current_->tools[i];
    foreign += t.foreign + intake_.foreign_dropped(static_cast<std::uint32_t>(i));
    claims += t.session.claims();
    jumps += t.validator.count(haptics::Verdict::kJump);
  }
  std::snprintf(
      buf, sizeof buf,
      "%" PRIu64 " ticks (world tick %" PRIu64 ", generation %" PRIu32 ")\n"
      "  wake lateness: p50 %.1f us, p90 %.1f us, p99 %.1f us, p99.9 %.1f us, max %.1f us\n"
      "  tick compute:  p50 %.1f us, p90 %.1f us, p99 %.1f us, p99.9 %.1f us, max %.1f us\n"
      "  step compute:  p50 %.1f us, p90 %.1f us, p99 %.1f us, p99.9 %.1f us, max %.1f us\n"
      "  overruns %" PRIu64 " (%" PRIu64 " slots skipped), rejected commands %" PRIu64
      " (foreign %" PRIu64 ", unknown tool %" PRIu64 "), claims %" PRIu64 ", jumps %" PRIu64
      ", watchdog events %" PRIu64 ", write failures %" PRIu64 ", log records dropped %" PRIu64
      ", command log write errors %" PRIu64 ", step exceptions %" PRIu64 "\n",
      loop_ticks_, world().state().tick, generation_, us(lateness_.percentile(0.5)),
      us(lateness_.percentile(0.9)), us(lateness_.percentile(0.99)),
      us(lateness_.percentile(0.999)), us(lateness_.max()), us(compute_.percentile(0.5)),
      us(compute_.percentile(0.9)), us(compute_.percentile(0.99)),
      us(compute_.percentile(0.999)), us(compute_.max()), us(step_.percentile(0.5)),
      us(step_.percentile(0.9)), us(step_.percentile(0.99)), us(step_.percentile(0.999)),
      us(step_.max()), overruns_, skipped_slots_, rejected_commands(), foreign,
      intake_.unknown_dropped(), claims, jumps, watchdog_events(), write_failures(), log_.dropped(),
      command_log_write_errors_.load(), step_exceptions_);
  std::string probe;
  std::uint64_t allocations = 0, frees = 0;
  if (tick_heap_calls(allocations, frees)) {
    probe = "\n  heap calls in the ticks: " + std::to_string(allocations) + " allocations, " +
            std::to_string(frees) + " frees";
    if (tick_heap_calls_since_mark(allocations, frees))
      probe += "; since the mark: " + std::to_string(allocations) + " allocations, " +
               std::to_string(frees) + " frees";
  }
  for (const auto& [thread, name] : {std::pair{ProbedThread::kPublisher, "publisher"},
                                     std::pair{ProbedThread::kControl, "control plane"},
                                     std::pair{ProbedThread::kOutput, "output"}}) {
    if (!thread_heap_calls(thread, allocations, frees)) continue;
    probe += std::string("\n  heap calls in the ") + name + " thread: " + std::to_string(allocations) +
             " allocations, " + std::to_string(frees) + " frees";
    if (thread_heap_calls_since_mark(thread, allocations, frees))
      probe += "; since the mark: " + std::to_string(allocations) + " allocations, " +
               std::to_string(frees) + " frees";
  }
  probe += "\n  outputs: " + std::to_string(outputs_handed_off()) + " sets queued by the tick, " +
           std::to_string(outputs_written()) +
           (outputs_inline_ ? " written by the tick's thread after each tick (not real-time), "
                            : " written by the output thread, ") +
           std::to_string(outputs_dropped()) + " samples dropped (output queue full), " +
           std::to_string(output_write_failures_.load()) + " failed writes";
  char delay[160];
  std::snprintf(delay, sizeof delay, "; hand-off to write p50 %.1f us, p99 %.1f us, p99.9 %.1f us, max %.1f us",
                us(output_delay_.percentile(0.5)), us(output_delay_.percentile(0.99)),
                us(output_delay_.percentile(0.999)), us(output_delay_.max()));
  probe += delay;
  // The pooled sertype's buffers of the tick's two topics (exhausted: writes refused).
  for (const auto& [name, st] : {std::pair{"ToolFeedback", fb_topic_.pool_stats()},
                                 std::pair{"SimStatus", status_topic_.pool_stats()}})
    probe += std::string("\n  ") + name + " serdata pool: " + std::to_string(st.taken) +
             " taken, at most " + std::to_string(st.max_in_use) + " of " +
             std::to_string(st.capacity) + " in use, " + std::to_string(st.exhausted) + " exhausted";
  return buf + histogram_line("wake lateness", lateness_) + "\n" +
         histogram_line("tick compute ", compute_) + "\n" + histogram_line("step compute ", step_) +
         probe;
}

}  // namespace kudaku::server
