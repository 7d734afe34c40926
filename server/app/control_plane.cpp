#include "app/control_plane.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <new>
#include <system_error>

#include "app/server_loop.hpp"
#include "config/scene_loader.hpp"
#include "rt/sched.hpp"

namespace kudaku::server {

namespace {

template <std::size_t N>
std::string text_of(const char (&field)[N]) {
  // Bounded strings arrive terminated (Cyclone checks the bound), but never trust it.
  return std::string(field, strnlen(field, N));
}

template <std::size_t N>
void copy_text(char (&dst)[N], const std::string& src) {
  std::snprintf(dst, N, "%s", src.c_str());
}

// For logs and replies: printable ASCII only, bounded.
std::string printable(const std::string& s, std::size_t max = 80) {
  std::string out;
  for (char c : s.substr(0, max)) out += (c >= 0x20 && c < 0x7f) ? c : '?';
  if (s.size() > max) out += "...";
  return out;
}

// Instances (clients with a live writer) the reader holds: twice the client table, so the table's
// own bound (least recently used forgotten) is what a crowd of clients meets first.
dds::Qos control_reader_qos(int max_clients) {
  const int instances = 2 * max_clients;
  return dds::Qos(dds::preset_qos(dds::QosPreset::kControl))
      .resource_limits(instances * dds::kControlDepth, instances, dds::kControlDepth);
}

}  // namespace

// A scene being built off the tick. Shared with the loader thread, which may outlive the plane
// at shutdown (it is then abandoned): everything it uses is in here.
struct ControlPlane::LoadJob {
  // Inputs.
  bool reset = false;
  std::string request;                  // LOAD_SCENE's argument
  std::optional<SceneCatalog> catalog;  // a copy
  LoadedScene current;                  // RESET: the scene to rebuild
  config::ServerConfig config;
  haptics::DeviceProfile profile;
  kudaku_SimControlRequest req{};
  // Outputs.
  std::atomic<bool> done{false};
  std::unique_ptr<PreparedScene> result;
  std::string name;   // the scene's name for replies
  std::string error;  // a refusal, safe to send

  void run() noexcept {
    try {
      LoadedScene scene;
      if (reset) {
        name = current.path;
        scene = current;
      } else {
        const ResolvedScene r = catalog->resolve(request);
        name = r.name;
        std::string text = catalog->read(r);
        catalog->check_structure(text, r.name);
        // Mesh files beside the scene file, never outside the scenes directory.
        config::SceneFiles files;
        files.base_dir = std::filesystem::path(r.path).parent_path().string();
        files.confine_dir = catalog->canonical_dir();
        scene = load_scene_text_for_device(std::move(text), r.name, {}, profile, files);
        catalog->check_budget(catalog->estimate(scene.desc), r.name);
      }
      result = prepare_scene(std::move(scene), config, profile);
    } catch (const SceneRefused& e) {
      error = e.what();
    } catch (const config::ConfigError& e) {
      error = e.what();  // file (the scene's name), line, key path, value, range
    } catch (const std::bad_alloc&) {
      error = "LOAD_SCENE '" + printable(request) + "': out of memory while building the scene";
    } catch (const std::exception& e) {
      error = "LOAD_SCENE '" + printable(request) + "': cannot build the scene: " + printable(e.what(), 160);
    } catch (...) {
      error = "LOAD_SCENE '" + printable(request) + "': cannot build the scene";
    }
    done.store(true, std::memory_order_release);
  }
};

ControlPlane::ControlPlane(ServerLoop& loop, const dds::Participant& participant,
                           const config::ServerConfig& config, const haptics::DeviceProfile& profile)
    : loop_(loop),
      config_(config),
      profile_(profile),
      current_scene_(loop.scene()),
      req_topic_(participant),
      reply_topic_(participant),
      topo_topic_(participant),
      scene_topic_(participant),
      req_reader_(dds::check_entity(
          dds_create_reader(participant.handle(), req_topic_.handle(),
                            control_reader_qos(config.control.max_clients).get(), nullptr),
          "dds_create_reader", kudaku_TOPIC_SIM_CONTROL_REQUEST)),
      reply_writer_(reply_topic_, dds::Qos(dds::preset_qos(dds::QosPreset::kControl))
                                      .reliable(kReplyMaxBlocking)),
      topo_writer_(topo_topic_, dds::Qos(dds::preset_qos(dds::QosPreset::kTopology))
                                    .reliable(kReplyMaxBlocking)),
      scene_writer_(scene_topic_, dds::Qos(dds::preset_qos(dds::QosPreset::kTopology))
                                      .reliable(kReplyMaxBlocking)) {
  SceneLimits limits;
  limits.dir = config.scenes.dir;
  limits.max_file_bytes = config.scenes.max_file_bytes;
  limits.max_masses = config.scenes.max_masses;
  limits.step_budget_ns = config.scenes.step_budget * config.period_s * 1e9;
  step_ns_per_mass_ = config.scenes.step_cost_per_mass_us * 1e3;
  if (step_ns_per_mass_ <= 0) step_ns_per_mass_ = measure_step_ns_per_mass();
  limits.step_ns_per_mass = step_ns_per_mass_;
  try {
    catalog_.emplace(limits);
  } catch (const SceneRefused& e) {
    catalog_error_ = e.what();
    spdlog::warn("LOAD_SCENE is off: {}", catalog_error_);
  }
  clients_.reserve(static_cast<std::size_t>(config.control.max_clients));
  pending_.reserve(64);
}

ControlPlane::~ControlPlane() {
  stop();
  if (loader_.joinable()) {
    if (job_ && job_->done.load()) {
      loader_.join();
    } else {
      loader_.detach();  // abandoned: its job keeps what it uses alive
    }
  }
}

void ControlPlane::start() {
  if (thread_.joinable()) return;
  stop_.store(false);
  thread_ = std::thread([this] { run(); });
}

void ControlPlane::stop() {
  if (!thread_.joinable()) return;
  stop_.store(true);
  thread_.join();
}

void ControlPlane::run() {
  rt::set_thread_name("kudaku-control");
  while (!stop_.load()) {
    ServerLoop::probe_round_begin(ServerLoop::ProbedThread::kControl);
    try {
      poll();
    } catch (const std::exception& e) {
      spdlog::error("control: {} (the request is dropped; the control plane goes on)", e.what());
    } catch (...) {
      spdlog::error("control: unknown exception (the request is dropped; the control plane goes on)");
    }
    ServerLoop::probe_round_end(ServerLoop::ProbedThread::kControl);
    timespec ts{0, static_cast<long>(config_.period_s * 1e9)};  // non-real-time: relative is fine
    nanosleep(&ts, nullptr);
  }
}

ControlPlane::Counters ControlPlane::counters() {
  dds_sample_rejected_status_t st{};
  std::lock_guard<std::mutex> lock(counters_mutex_);
  if (dds_get_sample_rejected_status(req_reader_.get(), &st) == DDS_RETCODE_OK)
    counters_.samples_rejected += st.total_count_change;
  return counters_;
}

void ControlPlane::poll() {
  // 1. What the tick has carried out.
  ControlAck a;
  while (loop_.acks_->try_pop(a)) on_ack(a);
  // 2. A load that finished.
  if (job_ && job_->done.load(std::memory_order_acquire)) finish_load();
  // 3. Requests that waited behind one of their client's.
  run_deferred();
  // 4. New requests, a bounded number.
  const auto max = static_cast<std::size_t>(config_.control.max_requests_per_tick);
  std::vector<kudaku_SimControlRequest> batch(max);  // not the tick: may allocate
  std::vector<void*> ptrs(max);
  std::vector<dds_sample_info_t> infos(max);
  for (std::size_t i = 0; i < max; ++i) ptrs[i] = &batch[i];
  const dds_return_t n = dds_take(req_reader_.get(), ptrs.data(), infos.data(), max,
                                  static_cast<std::uint32_t>(max));
  for (dds_return_t i = 0; i < n; ++i) {
    const std::size_t k = static_cast<std::size_t>(i);
    if (infos[k].valid_data) {
      {
        std::lock_guard<std::mutex> lock(counters_mutex_);
        ++counters_.requests;
      }
      dispatch(batch[k]);
    } else if (infos[k].instance_state != DDS_IST_ALIVE) {
      // The client left: forget its record (dds_take returns oldest first, so its own requests
      // were answered before this notice).
      const std::string id = text_of(batch[k].client_id);
      clients_.erase(std::remove_if(clients_.begin(), clients_.end(),
                                    [&](const ClientRecord& c) { return c.client_id == id; }),
                     clients_.end());
    }
  }
}

bool ControlPlane::busy(const std::string& client) const {
  for (const Pending& p : pending_)
    if (client == text_of(p.request.client_id)) return true;
  for (const kudaku_SimControlRequest& r : deferred_)
    if (client == text_of(r.client_id)) return true;
  return false;
}

void ControlPlane::dispatch(const kudaku_SimControlRequest& req) {
  const std::string client = text_of(req.client_id);
  if (!busy(client)) {
    handle(req);
    return;
  }
  // A retry of the pending request itself: answered with it, not queued.
  for (Pending& p : pending_) {
    if (client == text_of(p.request.client_id) && p.request.request_id == req.request_id) {
      ++p.copies;
      return;
    }
  }
  if (deferred_.size() >= kMaxDeferred) {
    {
      std::lock_guard<std::mutex> lock(counters_mutex_);
      ++counters_.refused_busy;
    }
    reply(req, false, "busy: too many requests waiting; retry", 0, loop_.shared_generation_.load(),
          /*remember=*/false);
    return;
  }
  deferred_.push_back(req);
}

void ControlPlane::run_deferred() {
  // In arrival order; a client's later requests stay behind one that became pending.
  for (std::size_t i = 0; i < deferred_.size();) {
    const std::string client = text_of(deferred_[i].client_id);
    bool pending = false;
    for (const Pending& p : pending_) pending = pending || client == text_of(p.request.client_id);
    bool earlier = false;  // an earlier deferred request of the same client still waits
    for (std::size_t j = 0; j < i; ++j) earlier = earlier || client == text_of(deferred_[j].client_id);
    if (pending || earlier) {
      ++i;
      continue;
    }
    const kudaku_SimControlRequest req = deferred_[i];
    deferred_.erase(deferred_.begin() + static_cast<std::ptrdiff_t>(i));
    handle(req);
    i = 0;  // handling may have made a client pending: look again from the front
  }
}

ControlPlane::ClientRecord* ControlPlane::find_client(const std::string& id) {
  for (ClientRecord& c : clients_)
    if (c.client_id == id) return &c;
  return nullptr;
}

ControlPlane::ClientRecord& ControlPlane::remember_client(const std::string& id) {
  if (ClientRecord* c = find_client(id)) {
    c->last_used = ++use_counter_;
    return *c;
  }
  if (clients_.size() >= static_cast<std::size_t>(config_.control.max_clients)) {
    auto oldest = std::min_element(clients_.begin(), clients_.end(),
                                   [](const ClientRecord& a, const ClientRecord& b) {
                                     return a.last_used < b.last_used;
                                   });
    *oldest = ClientRecord{};
    oldest->client_id = id;
    oldest->last_used = ++use_counter_;
    std::lock_guard<std::mutex> lock(counters_mutex_);
    ++counters_.clients_evicted;
    return *oldest;
  }
  clients_.push_back(ClientRecord{});
  clients_.back().client_id = id;
  clients_.back().last_used = ++use_counter_;
  return clients_.back();
}

void ControlPlane::reply(const kudaku_SimControlRequest& req, bool ok, const std::string& message,
                         std::uint64_t effective_tick, std::uint32_t generation, bool remember) {
  const std::string client = text_of(req.client_id);
  if (remember) {  // the answer a retry of this request gets
    ClientRecord& rec = remember_client(client);
    rec.request_id = req.request_id;
    rec.ok = ok;
    rec.effective_tick = ok ? effective_tick : 0;
    rec.generation = generation;
    rec.message = message;
  }
  kudaku_SimControlReply r{};
  copy_text(r.client_id, client);
  r.request_id = req.request_id;
  r.ok = ok;
  r.effective_tick = ok ? effective_tick : 0;
  r.generation = generation;
  copy_text(r.message, message);
  if (reply_writer_.write(r) != DDS_RETCODE_OK) {
    std::lock_guard<std::mutex> lock(counters_mutex_);
    ++counters_.write_failures;
  }
  if (ok)
    spdlog::info("control from {}: request {}: {}", printable(client), req.request_id, message);
  else
    spdlog::warn("control from {}: request {} refused: {}", printable(client), req.request_id,
                 message);
}

bool ControlPlane::post(std::uint64_t id, int kind, PreparedScene* scene) {
  ControlAction a;
  a.kind = static_cast<ControlAction::Kind>(kind);
  a.id = id;
  a.scene = scene;
  return loop_.actions_->try_push(a);
}

void ControlPlane::handle(const kudaku_SimControlRequest& req) {
  const std::string client = text_of(req.client_id);
  const std::uint32_t generation = loop_.shared_generation_.load();  // read only here and after acks
  if (const ClientRecord* rec = find_client(client)) {
    if (req.request_id == rec->request_id) {  // a retry: answer again, do not run it twice
      kudaku_SimControlReply r{};
      copy_text(r.client_id, client);
      r.request_id = rec->request_id;
      r.ok = rec->ok;
      r.effective_tick = rec->effective_tick;
      r.generation = rec->generation;
      copy_text(r.message, rec->message);
      (void)reply_writer_.write(r);
      return;
    }
    if (req.request_id < rec->request_id) {
      // Not remembered: the record must keep the newest request, or a retry of that one
      // would look new and run a second time.
      reply(req, false,
            "request_id " + std::to_string(req.request_id) + " is below the last one seen (" +
                std::to_string(rec->request_id) + ")",
            0, generation, /*remember=*/false);
      return;
    }
  }
  auto refuse_busy = [&](const std::string& why) {
    {
      std::lock_guard<std::mutex> lock(counters_mutex_);
      ++counters_.refused_busy;
    }
    reply(req, false, why, 0, generation);
  };
  switch (req.command) {
    case kudaku_CONTROL_PAUSE:
    case kudaku_CONTROL_RESUME: {
      const bool pause = req.command == kudaku_CONTROL_PAUSE;
      const std::uint64_t id = ++next_action_id_;
      if (pending_.size() >= 64 ||
          !post(id, static_cast<int>(pause ? ControlAction::Kind::kPause : ControlAction::Kind::kResume),
                nullptr)) {
        refuse_busy("busy: too many requests in flight; retry");
        return;
      }
      pending_.push_back(Pending{id, req, pause ? "paused" : "running", 1});
      return;
    }
    case kudaku_CONTROL_SNAPSHOT: {
      // One snapshot in flight at a time: a request that comes meanwhile is answered with it.
      for (const Pending& p : pending_) {
        if (p.snapshot) {
          if (pending_.size() >= 64) break;
          pending_.push_back(Pending{p.action_id, req, p.done_message, 1, true});
          return;
        }
      }
      const std::uint64_t id = ++next_action_id_;
      if (pending_.size() >= 64 ||
          !post(id, static_cast<int>(ControlAction::Kind::kSnapshot), nullptr)) {
        refuse_busy("busy: too many requests in flight; retry");
        return;
      }
      pending_.push_back(Pending{id, req, "snapshot on " + std::string(kudaku_TOPIC_WORLD_SNAPSHOT),
                                 1, true});
      return;
    }
    case kudaku_CONTROL_RESET:
    case kudaku_CONTROL_LOAD_SCENE: {
      const bool reset = req.command == kudaku_CONTROL_RESET;
      if (job_) {
        refuse_busy("busy: scene '" + printable(job_->name.empty() ? job_->request : job_->name) +
                    "' is being loaded; retry when it is done");
        return;
      }
      if (!reset && !catalog_) {
        reply(req, false, "LOAD_SCENE is off: " + catalog_error_, 0, generation);
        return;
      }
      start_load(req, reset);
      return;
    }
    case kudaku_CONTROL_SET_PARAMETER: {
      const std::string name = text_of(req.argument);
      const std::string value = text_of(req.value);
      if (name == "state_every") {
        // Digits only: no sign, no spaces, no base prefix, no exponent.
        const bool digits = !value.empty() && value.size() <= 6 &&
                            std::all_of(value.begin(), value.end(), [](char c) { return c >= '0' && c <= '9'; });
        const long v = digits ? std::strtol(value.c_str(), nullptr, 10) : -1;
        if (v < 1 || v > 100000) {
          reply(req, false, "state_every = '" + printable(value) + "': an integer in [1, 100000]", 0,
                generation);
        } else {
          loop_.state_every_ticks_.store(static_cast<int>(v));
          reply(req, true, "state_every = " + std::to_string(v), loop_.shared_world_tick_.load(),
                generation);
        }
      } else if (name == "log_level") {
        const auto lvl = spdlog::level::from_str(value);
        if (lvl == spdlog::level::off && value != "off") {
          reply(req, false, "log_level = '" + printable(value) + "': trace, debug, info, warn, error",
                0, generation);
        } else {
          spdlog::set_level(lvl);
          reply(req, true, "log_level = " + value, loop_.shared_world_tick_.load(), generation);
        }
      } else {
        reply(req, false, "unknown parameter '" + printable(name) + "'; settable: state_every, log_level",
              0, generation);
      }
      return;
    }
  }
  reply(req, false, "unknown command " + std::to_string(static_cast<int>(req.command)), 0,
        generation);
}

void ControlPlane::start_load(const kudaku_SimControlRequest& req, bool reset) {
  auto job = std::make_shared<LoadJob>();
  job->reset = reset;
  job->request = text_of(req.argument);
  if (catalog_) job->catalog = *catalog_;
  if (reset) job->current = current_scene_;
  job->config = config_;
  job->profile = profile_;
  job->req = req;
  if (loader_.joinable()) loader_.join();
  pending_.push_back(Pending{0, req, {}, 1});
  loop_.loading_.store(true);
  job_ = job;
  try {
    loader_ = std::thread([job] {
      rt::set_thread_name("kudaku-loader");
      job->run();  // noexcept: every failure becomes the job's error
    });
  } catch (const std::system_error& e) {
    // No loader thread (the system is out of threads): the request fails, nothing waits for it.
    job_.reset();
    pending_.pop_back();
    loop_.loading_.store(false);
    reply(req, false, std::string("cannot start the scene loader: ") + e.what(), 0,
          loop_.shared_generation_.load());
  }
}

void ControlPlane::finish_load() {
  std::shared_ptr<LoadJob> job = std::move(job_);
  job_.reset();
  if (loader_.joinable()) loader_.join();
  const kudaku_SimControlRequest& req = job->req;
  const auto it = std::find_if(pending_.begin(), pending_.end(),
                               [](const Pending& p) { return p.action_id == 0; });
  const int copies = it != pending_.end() ? it->copies : 1;
  if (it != pending_.end()) pending_.erase(it);
  if (!job->result) {
    loop_.loading_.store(false);
    for (int c = 0; c < copies; ++c) reply(req, false, job->error, 0, loop_.shared_generation_.load());
    return;
  }
  // Instances the tick will write for the new tools, registered here (registration allocates).
  loop_.register_tool_instances(job->result->tool_ids);
  const std::uint64_t id = ++next_action_id_;
  PreparedScene* scene = job->result.release();
  if (!post(id, static_cast<int>(ControlAction::Kind::kSwap), scene)) {
    delete scene;
    loop_.loading_.store(false);
    {
      std::lock_guard<std::mutex> lock(counters_mutex_);
      ++counters_.refused_busy;
    }
    reply(req, false, "busy: too many requests in flight; retry", 0, loop_.shared_generation_.load());
    return;
  }
  const std::string done = job->reset ? std::string("reset") : "loaded " + job->name;
  pending_.push_back(Pending{id, req, done, copies});
}

void ControlPlane::on_ack(const ControlAck& a) {
  if (a.retired != nullptr) {
    // A swap: the new scene runs. Free the old one here, off the tick, then announce the new.
    delete a.retired;
    current_scene_ = loop_.scene();
    publish_scene(current_scene_, loop_.world(), a.generation);
    loop_.loading_.store(false);
  }
  // Every request this action carried out (several for a snapshot), in arrival order.
  for (;;) {
    const auto it = std::find_if(pending_.begin(), pending_.end(),
                                 [&](const Pending& p) { return p.action_id == a.id; });
    if (it == pending_.end()) return;
    std::string message = it->done_message;
    if (a.retired != nullptr) message += ", generation " + std::to_string(a.generation);
    if (it->snapshot)
      message += ": tick " + std::to_string(a.effective_tick) + ", generation " +
                 std::to_string(a.generation);
    const kudaku_SimControlRequest req = it->request;
    const int copies = it->copies;
    pending_.erase(it);
    for (int c = 0; c < copies; ++c) reply(req, true, message, a.effective_tick, a.generation);
  }
}

void ControlPlane::publish_scene(const LoadedScene& scene, const core::World& world,
                                 std::uint32_t generation) {
  const core::Model& m = world.model();
  std::uint64_t failures = 0;
  for (core::Index b = 0; b < m.bodies.size(); ++b) {
    const core::BodyInfo& info = m.bodies[b];
    dds::Sample<kudaku_BodyTopology> s;
    s->body_id = b;
    s->generation = generation;
    s->name = dds_string_dup(m.body_names[b].c_str());
    s->is_tool = m.tool_of_body[b] >= 0;
    s->mass_count = info.mass_count;
    s->spacing = scene.desc.bodies[b].spacing_m;
    dds::resize(s->springs, info.spring_count);
    dds::resize(s->rest_lengths, info.spring_count);
    for (core::Index i = 0; i < info.spring_count; ++i) {
      const core::Index sp = info.first_spring + i;
      s->springs._buffer[i] = {m.spring_a[sp] - info.first_mass, m.spring_b[sp] - info.first_mass};
      s->rest_lengths._buffer[i] = m.spring_params[sp].rest_m;
    }
    if (topo_writer_.write(*s) != DDS_RETCODE_OK) ++failures;
  }
  // Bodies of an earlier, larger scene: dispose so late joiners do not receive them.
  for (core::Index b = static_cast<core::Index>(m.bodies.size()); b < published_bodies_; ++b) {
    kudaku_BodyTopology key{};
    key.body_id = b;
    (void)topo_writer_.dispose(key);
  }
  published_bodies_ = static_cast<std::uint32_t>(m.bodies.size());

  dds::Sample<kudaku_SceneInfo> info;
  info->generation = generation;
  info->protocol_version = kudaku_PROTOCOL_VERSION;
  info->server_version = dds_string_dup(KUDAKU_VERSION);
  info->scene_path = dds_string_dup(scene.path.c_str());
  info->scene_yaml = dds_string_dup(scene.yaml.c_str());
  dds::resize(info->overrides, static_cast<std::uint32_t>(scene.overrides.size()));
  for (std::size_t i = 0; i < scene.overrides.size(); ++i)
    info->overrides._buffer[i] = dds_string_dup(scene.overrides[i].c_str());
  info->dt = m.dt_s;
  if (scene_writer_.write(*info) != DDS_RETCODE_OK) ++failures;
  if (failures != 0) {
    spdlog::error("topology / SceneInfo of generation {}: {} writes failed (a reader is not "
                  "keeping up); late joiners may miss them",
                  generation, failures);
    std::lock_guard<std::mutex> lock(counters_mutex_);
    counters_.write_failures += failures;
  }
}

}  // namespace kudaku::server
