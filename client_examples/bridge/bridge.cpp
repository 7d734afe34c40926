#include "bridge/bridge.hpp"

#include "dds/kudaku_dds.hpp"
#include "recorder/recorder.hpp"

#include "bridge/ws_server.hpp"

#include <dds/ddsi/ddsi_serdata.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <map>
#include <mutex>
#include <stdexcept>
#include <thread>

namespace kudaku::bridge {

namespace {

constexpr std::uint32_t kTakeBatch = 64;
constexpr std::int32_t kHistoryDepth = 256;  // per instance; taken every poll (tens of ms)

std::int64_t steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// What the DDS thread hands over: the messages of one poll, in one buffer.
struct Batch {
  struct Item {
    std::uint32_t channel;
    std::uint64_t log_time_ns;
    std::size_t offset, size;
    // A message of a latched topic (BodyTopology, SceneInfo): kept per key for clients that
    // subscribe later; `latch_clear` first forgets the channel's older ones (a new generation).
    bool latch = false, latch_clear = false;
    std::uint32_t latch_key = 0;
  };
  std::vector<Item> items;
  std::vector<std::uint8_t> bytes;
};

}  // namespace

std::string validate(const BridgeOptions& o) {
  if (o.address.empty()) return "--address is empty";
  if (o.client_buffer_bytes < std::size_t{64} * 1024 || o.client_buffer_bytes > (std::size_t{1} << 32))
    return "--client-buffer " + std::to_string(o.client_buffer_bytes >> 20) +
           " MiB is not in 0.0625..4096 MiB";
  if (o.backlog_bytes < o.client_buffer_bytes)
    return "the backlog limit must be at least the client buffer";
  if (o.max_clients < 1 || o.max_clients > 1000)
    return "--max-clients " + std::to_string(o.max_clients) + " is not in 1..1000";
  if (o.scene) return foxglove::validate(o.scene_options);
  return {};
}

struct Bridge::Impl {
  BridgeOptions options;

  // ---- DDS side (the polling thread) ----
  // One per topic the bridge may read. The reader exists only while someone needs its topic
  // (a client subscribed to it, or to a derived channel made from it): a DDS reader costs the
  // server a send on every write, so an idle bridge costs it nothing but the rare latched topics.
  struct Reader {
    TopicStats stats;
    const dds::TopicSpec* spec = nullptr;
    dds::Entity topic, reader, readcond;
    std::uint32_t channel = 0;  // 0: read for the scene only, not served
    bool latched = false;       // transient-local: late subscribers get the current samples
    bool always = false;        // read whether or not anyone needs it (the latched topics)
    std::int64_t unneeded_since_ns = 0;
    std::uint64_t lost_before = 0;  // sample-lost counts of closed readers
  };
  std::vector<std::unique_ptr<Reader>> readers;
  dds_entity_t participant = 0;
  dds_entity_t waitset = 0;
  std::unique_ptr<foxglove::SceneBuilder> scene;
  std::array<std::uint32_t, foxglove::kSceneChannelCount> scene_channel{};
  std::vector<foxglove::DerivedMessage> derived;
  std::vector<std::uint8_t> sample;
  std::array<std::uint64_t, foxglove::kSceneChannelCount> derived_count{};

  std::vector<Channel> channels;
  // Connections subscribed per channel id (written by the network thread, read by the DDS
  // thread to skip what nobody wants).
  std::vector<std::atomic<std::uint32_t>> subscribers;
  dds::Sample<kudaku_BodyTopology> topology;  // decoded for its key and generation
  bool have_topology_generation = false;
  std::uint32_t topology_generation = 0;
  std::atomic<std::size_t> backlog{0};
  std::atomic<std::uint64_t> backlog_dropped{0};

  // ---- network side (the network thread) ----
  struct Session {
    Subscriptions subscriptions;
    ClientStats stats;
    std::int64_t opened_ns = 0;
    std::int64_t last_drop_status_ns = 0;
    std::uint64_t dropped_since_status = 0;
  };
  std::unique_ptr<WsServer> server;
  std::map<std::uint64_t, Session> sessions;
  struct Latched {
    std::uint64_t log_time_ns = 0;
    std::vector<std::uint8_t> bytes;
  };
  std::map<std::uint32_t, std::map<std::uint32_t, Latched>> latched;  // channel -> key -> last
  std::vector<std::uint8_t> frame;
  std::string session_id;
  bool stopped = false;

  // Client counts, kept by the network thread, read by stats().
  std::mutex stats_mutex;
  std::vector<ClientStats> finished_clients;
  std::map<std::uint64_t, ClientStats> live_clients;

  explicit Impl(BridgeOptions o) : options(std::move(o)) {}

  void publish_client(const Session& s) {
    std::lock_guard<std::mutex> lock(stats_mutex);
    ClientStats c = s.stats;
    c.connected_s = static_cast<double>(steady_ns() - s.opened_ns) * 1e-9;
    c.subscriptions = s.subscriptions.size();
    live_clients[c.id] = c;
  }

  void count_subscribers(const Subscriptions& subs, int delta) {
    for (const auto& [id, channel] : subs.by_id())
      if (channel < subscribers.size())
        subscribers[channel].fetch_add(static_cast<std::uint32_t>(delta));
  }

  // A closed or failing connection is left to its close handler.
  void send_text(std::uint64_t id, const std::string& text) {
    (void)server->send(id, text.data(), text.size(), false);
  }

  void on_open(std::uint64_t id, const std::string& remote) {
    Session s;
    s.opened_ns = steady_ns();
    s.stats.id = id;
    s.stats.connected = true;
    s.stats.remote = remote;
    std::map<std::string, std::string> meta = {{"kudaku", "kudaku-bridge"}};
    if (options.scene) meta["scene_rate_hz"] = std::to_string(options.scene_options.rate_hz);
    send_text(id, server_info_json("kudaku-bridge", meta, session_id));
    send_text(id, advertise_json(channels));
    publish_client(sessions.emplace(id, std::move(s)).first->second);
  }

  void on_close(std::uint64_t id) {
    const auto it = sessions.find(id);
    if (it == sessions.end()) return;
    count_subscribers(it->second.subscriptions, -1);
    it->second.stats.connected = false;
    publish_client(it->second);
    {
      std::lock_guard<std::mutex> lock(stats_mutex);
      finished_clients.push_back(live_clients[id]);
      live_clients.erase(id);
    }
    sessions.erase(it);
  }

  void on_message(std::uint64_t id, const std::string& payload, bool binary) {
    const auto it = sessions.find(id);
    if (it == sessions.end()) return;
    Session& s = it->second;
    if (binary) {
      ++s.stats.refused;
      send_text(id, status_json(StatusLevel::kError,
                                "kudaku-bridge: binary messages (client publishing, service "
                                "calls) are not supported"));
      publish_client(s);
      return;
    }
    count_subscribers(s.subscriptions, -1);
    const auto before = s.subscriptions.by_id();
    const auto problems = s.subscriptions.apply(payload, channels);
    count_subscribers(s.subscriptions, +1);
    for (const auto& p : problems) {
      ++s.stats.refused;
      send_text(id, status_json(StatusLevel::kError, "kudaku-bridge: " + p));
    }
    // A new subscription to a latched topic starts with its current samples.
    for (const auto& [sub, channel] : s.subscriptions.by_id()) {
      if (before.count(sub) != 0) continue;
      const auto l = latched.find(channel);
      if (l == latched.end()) continue;
      for (const auto& [key, m] : l->second)
        send_data(id, s, sub, m.log_time_ns, m.bytes.data(), m.bytes.size());
    }
    publish_client(s);
  }

  void send_data(std::uint64_t id, Session& s, std::uint32_t sub, std::uint64_t log_time_ns,
                 const std::uint8_t* data, std::size_t size) {
    if (server->buffered_bytes(id) > options.client_buffer_bytes) {
      ++s.stats.dropped;
      ++s.dropped_since_status;
      return;
    }
    message_data(sub, log_time_ns, data, size, frame);
    if (!server->send(id, frame.data(), frame.size(), true)) return;
    ++s.stats.messages;
    s.stats.bytes += size;
  }

  // Writes one poll's messages to every subscribed connection (network thread).
  void deliver(const Batch& batch) {
    const std::int64_t now = steady_ns();
    for (const Batch::Item& item : batch.items) {
      if (!item.latch) continue;
      auto& kept = latched[item.channel];
      if (item.latch_clear) kept.clear();
      Latched& l = kept[item.latch_key];
      l.log_time_ns = item.log_time_ns;
      l.bytes.assign(batch.bytes.begin() + static_cast<std::ptrdiff_t>(item.offset),
                     batch.bytes.begin() + static_cast<std::ptrdiff_t>(item.offset + item.size));
    }
    for (auto& [id, s] : sessions) {
      bool changed = false;
      for (const Batch::Item& item : batch.items) {
        std::uint32_t sub = 0;
        if (!s.subscriptions.find(item.channel, sub)) continue;
        changed = true;
        send_data(id, s, sub, item.log_time_ns, batch.bytes.data() + item.offset, item.size);
      }
      if (s.dropped_since_status > 0 && now - s.last_drop_status_ns > 1'000'000'000) {
        // Queued behind the data it could not send: the client sees it once it catches up.
        send_text(id, status_json(StatusLevel::kWarning,
                                  "kudaku-bridge: " + std::to_string(s.dropped_since_status) +
                                      " messages dropped for this connection: it reads more "
                                      "slowly than kudaku publishes",
                                  "kudaku-bridge-dropped"));
        s.dropped_since_status = 0;
        s.last_drop_status_ns = now;
      }
      if (changed) publish_client(s);
    }
  }

  // Marks a latched topic's item with its key: BodyTopology per body, cleared on a new
  // generation; SceneInfo (one instance) under key 0. A sample that does not decode is
  // passed on but not kept.
  void latch(Batch::Item& item, std::string_view topic) {
    if (topic != kudaku_TOPIC_BODY_TOPOLOGY) {
      item.latch = true;
      return;
    }
    std::string error;
    if (!dds::decode(std::span<const std::uint8_t>(sample), topology, error)) return;
    item.latch = true;
    item.latch_key = topology->body_id;
    if (!have_topology_generation || topology->generation != topology_generation) {
      item.latch_clear = have_topology_generation;
      have_topology_generation = true;
      topology_generation = topology->generation;
    }
  }

  // Whether a topic's reader is needed now (DDS thread).
  bool needed(const Reader& r) const {
    if (r.always) return true;
    if (r.channel != 0 && subscribers[r.channel].load() > 0) return true;
    if (!scene) return false;
    auto wanted = [&](foxglove::SceneChannel c) {
      return subscribers[scene_channel[static_cast<std::size_t>(c)]].load() > 0;
    };
    const std::string_view t = r.stats.topic;
    const bool bodies = wanted(foxglove::SceneChannel::kBodies),
               tools = wanted(foxglove::SceneChannel::kTools),
               frames = wanted(foxglove::SceneChannel::kTransforms);
    if (t == kudaku_TOPIC_BODY_STATE) return bodies || tools;  // tools: the arrow's tail
    if (t == kudaku_TOPIC_TOOL_FEEDBACK) return tools;
    if (t == kudaku_TOPIC_TOOL_INPUT) return tools || frames;
    return false;
  }

  void open_reader(Reader& r) {
    dds::Qos qos = dds::preset_qos(r.spec->preset);
    qos.keep_last(kHistoryDepth).deadline(DDS_INFINITY);
    r.reader = dds::Entity(dds::check_entity(
        dds_create_reader(participant, r.topic.get(), qos.get(), nullptr), "dds_create_reader",
        r.stats.topic));
    r.readcond = dds::Entity(dds::check_entity(
        dds_create_readcondition(r.reader.get(), DDS_ANY_STATE), "dds_create_readcondition",
        r.stats.topic));
    dds::check(dds_waitset_attach(waitset, r.readcond.get(), 0), "dds_waitset_attach",
               r.stats.topic);
  }

  void close_reader(Reader& r) {
    dds_sample_lost_status_t lost{};
    if (dds_get_sample_lost_status(r.reader.get(), &lost) == DDS_RETCODE_OK)
      r.lost_before += lost.total_count;
    (void)dds_waitset_detach(waitset, r.readcond.get());
    r.readcond.reset();
    r.reader.reset();
  }

  // Opens the readers needed now; closes those unneeded for kReaderLinger (so a client that
  // resubscribes at once does not wait for discovery again).
  void update_readers() {
    static constexpr std::int64_t kReaderLinger = 3'000'000'000;
    const std::int64_t now = steady_ns();
    for (auto& r : readers) {
      const bool need = needed(*r);
      if (need) r->unneeded_since_ns = 0;
      if (need && !r->reader) open_reader(*r);
      if (!need && r->reader) {
        if (r->unneeded_since_ns == 0) r->unneeded_since_ns = now;
        if (now - r->unneeded_since_ns >= kReaderLinger) close_reader(*r);
      }
    }
  }

  void add_channel(const std::string& topic, std::string_view schema_name,
                   std::string_view schema) {
    Channel c;
    c.id = static_cast<std::uint32_t>(channels.size() + 1);
    c.topic = topic;
    c.encoding = "cdr";
    c.schema_name = std::string(schema_name);
    c.schema = std::string(schema);
    c.schema_encoding = "omgidl";
    channels.push_back(std::move(c));
  }
};

Bridge::Bridge(dds_entity_t participant, BridgeOptions options)
    : impl_(std::make_unique<Impl>(std::move(options))) {
  Impl& m = *impl_;
  if (const std::string bad = validate(m.options); !bad.empty()) throw std::runtime_error(bad);

  // Readers: every served topic, and what the scene needs even when it is not served.
  auto scene_input = [](std::string_view t) {
    return t == kudaku_TOPIC_BODY_TOPOLOGY || t == kudaku_TOPIC_BODY_STATE ||
           t == kudaku_TOPIC_TOOL_FEEDBACK || t == kudaku_TOPIC_TOOL_INPUT ||
           t == kudaku_TOPIC_SCENE_INFO || t == kudaku_TOPIC_BODY_SURFACE;
  };
  m.participant = participant;
  m.waitset = dds::check_entity(dds_create_waitset(participant), "dds_create_waitset");
  for (const auto& s : dds::kAllTopics) {
    const bool served = recorder::topic_selected(m.options.topics, s.name);
    if (!served && !(m.options.scene && scene_input(s.name))) continue;
    auto r = std::make_unique<Impl::Reader>();
    r->stats.topic = s.name;
    r->spec = &s;
    r->topic = dds::Entity(dds::check_entity(
        dds_create_topic(participant, s.descriptor, s.name, dds::preset_qos(s.preset).get(),
                         nullptr),
        "dds_create_topic", s.name));
    // Read always: the latched topology, and BodySurface, whose changes build on each other
    // (the solids need every one, whoever is subscribed).
    r->always = s.preset == dds::QosPreset::kTopology || s.preset == dds::QosPreset::kSurface;
    if (served) {
      m.add_channel(s.name, s.descriptor->m_typename, recorder::kudaku_idl_text());
      r->channel = m.channels.back().id;
      r->latched = s.preset == dds::QosPreset::kTopology;
    }
    m.readers.push_back(std::move(r));
  }
  if (m.channels.empty()) throw std::runtime_error("no kudaku topic matches the --topics patterns");
  if (m.options.scene) {
    m.scene = std::make_unique<foxglove::SceneBuilder>(m.options.scene_options);
    for (std::size_t i = 0; i < foxglove::kSceneChannelCount; ++i) {
      m.add_channel(foxglove::kSceneChannels[i].topic, foxglove::kSceneChannels[i].schema_name,
                    foxglove::foxglove_idl_text());
      m.scene_channel[i] = m.channels.back().id;
    }
  }
  m.subscribers = std::vector<std::atomic<std::uint32_t>>(m.channels.size() + 1);
  m.update_readers();

  m.session_id = std::to_string(dds_time());
  WsServer::Options wo;
  wo.address = m.options.address;
  wo.port = m.options.port;
  wo.subprotocol = std::string(kSubprotocol);
  wo.max_connections = m.options.max_clients;
  wo.max_message_bytes = kMaxClientMessageBytes;
  WsServer::Handlers handlers;
  handlers.open = [&m](std::uint64_t id, const std::string& remote) { m.on_open(id, remote); };
  handlers.close = [&m](std::uint64_t id) { m.on_close(id); };
  handlers.message = [&m](std::uint64_t id, const std::string& p, bool binary) {
    m.on_message(id, p, binary);
  };
  m.server = std::make_unique<WsServer>(std::move(wo), std::move(handlers));
  m.server->start();
}

Bridge::~Bridge() {
  stop();
  if (impl_->waitset > 0) (void)dds_delete(impl_->waitset);
}

std::uint16_t Bridge::port() const noexcept { return impl_->server->port(); }
const std::vector<Channel>& Bridge::channels() const noexcept { return impl_->channels; }

void Bridge::poll(dds_duration_t timeout) {
  Impl& m = *impl_;
  if (m.stopped) return;
  if (const std::string f = m.server->failure(); !f.empty()) throw std::runtime_error(f);
  m.update_readers();
  (void)dds_waitset_wait(m.waitset, nullptr, 0, timeout);
  if (m.scene) {
    for (std::size_t i = 0; i < foxglove::kSceneChannelCount; ++i)
      m.scene->set_wanted(static_cast<foxglove::SceneChannel>(i),
                          m.subscribers[m.scene_channel[i]].load() > 0);
  }
  auto batch = std::make_shared<Batch>();
  auto append = [&](std::uint32_t channel, std::uint64_t log_time, const std::uint8_t* data,
                    std::size_t size) {
    batch->items.push_back({channel, log_time, batch->bytes.size(), size});
    batch->bytes.insert(batch->bytes.end(), data, data + size);
  };
  std::array<ddsi_serdata*, kTakeBatch> data{};
  std::array<dds_sample_info_t, kTakeBatch> info{};
  for (auto& r : m.readers) {
    if (!r->reader) continue;
    const bool wanted = r->channel != 0 && m.subscribers[r->channel].load() > 0;
    for (;;) {
      const dds_return_t n =
          dds_takecdr(r->reader.get(), data.data(), kTakeBatch, info.data(), DDS_ANY_STATE);
      if (n <= 0) break;
      const auto now = static_cast<std::uint64_t>(dds_time());
      for (dds_return_t i = 0; i < n; ++i) {
        if (info[i].valid_data) {
          ++r->stats.taken;
          const std::uint32_t size = ddsi_serdata_size(data[i]);
          m.sample.resize(size);
          ddsi_serdata_to_ser(data[i], 0, size, m.sample.data());
          bool forward = true;
          if (m.scene) {
            m.derived.clear();
            forward = m.scene->on_sample(r->stats.topic, m.sample, info[i].source_timestamp,
                                         m.derived);
            for (const auto& d : m.derived) {
              const auto c = static_cast<std::size_t>(d.channel);
              ++m.derived_count[c];
              append(m.scene_channel[c], now, d.cdr.data(), d.cdr.size());
            }
          }
          if (!forward) ++r->stats.thinned;
          if (r->latched) {
            // Always handed over (rare samples), so the latch is current for later clients.
            append(r->channel, now, m.sample.data(), m.sample.size());
            m.latch(batch->items.back(), r->stats.topic);
          } else if (forward && wanted) {
            append(r->channel, now, m.sample.data(), m.sample.size());
          }
        }
        ddsi_serdata_unref(data[i]);
      }
      if (static_cast<std::uint32_t>(n) < kTakeBatch) break;
    }
  }
  if (batch->items.empty()) return;
  const std::size_t bytes = batch->bytes.size();
  if (m.backlog.load() + bytes > m.options.backlog_bytes) {
    m.backlog_dropped.fetch_add(batch->items.size());
    return;
  }
  m.backlog.fetch_add(bytes);
  m.server->post([&m, batch, bytes] {
    m.deliver(*batch);
    m.backlog.fetch_sub(bytes);
  });
}

BridgeStats Bridge::stats() {
  Impl& m = *impl_;
  BridgeStats s;
  for (auto& r : m.readers) {
    r->stats.lost = r->lost_before;
    r->stats.matched_writers = 0;
    dds_sample_lost_status_t lost{};
    if (r->reader && dds_get_sample_lost_status(r->reader.get(), &lost) == DDS_RETCODE_OK)
      r->stats.lost += lost.total_count;
    dds_subscription_matched_status_t matched{};
    if (r->reader &&
        dds_get_subscription_matched_status(r->reader.get(), &matched) == DDS_RETCODE_OK)
      r->stats.matched_writers = matched.current_count;
    if (r->channel != 0) s.topics.push_back(r->stats);
  }
  if (m.scene) {
    for (std::size_t i = 0; i < foxglove::kSceneChannelCount; ++i)
      s.topics.push_back({foxglove::kSceneChannels[i].topic, m.derived_count[i], 0, 0, 0});
    s.scene = m.scene->stats();
  }
  {
    std::lock_guard<std::mutex> lock(m.stats_mutex);
    s.clients = m.finished_clients;
    for (const auto& [id, c] : m.live_clients) s.clients.push_back(c);
  }
  std::sort(s.clients.begin(), s.clients.end(),
            [](const ClientStats& a, const ClientStats& b) { return a.id < b.id; });
  s.backlog_dropped = m.backlog_dropped.load();
  return s;
}

void Bridge::stop() {
  Impl& m = *impl_;
  if (m.stopped) return;
  m.stopped = true;
  // Refresh every live client's counts and close the connections politely, then wait (up to
  // 2 s) for the close handshakes before stopping the loop.
  std::atomic<bool> closing{false};
  m.server->post([&m, &closing] {
    for (const auto& [id, s] : m.sessions) m.publish_client(s);
    m.server->close_all("kudaku-bridge stopping");
    closing = true;
  });
  const std::int64_t deadline = steady_ns() + 2'000'000'000;
  while (steady_ns() < deadline && m.server->failure().empty()) {
    bool done = false;
    {
      std::lock_guard<std::mutex> lock(m.stats_mutex);
      done = closing.load() && m.live_clients.empty();
    }
    if (done) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  m.server->stop();
  // Whoever was still connected is counted as finished.
  std::lock_guard<std::mutex> lock(m.stats_mutex);
  for (auto& [id, c] : m.live_clients) {
    c.connected = false;
    m.finished_clients.push_back(c);
  }
  m.live_clients.clear();
}

}  // namespace kudaku::bridge
