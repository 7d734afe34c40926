#include "fake_server.hpp"

#include "kudaku_client/clock.hpp"

#include <algorithm>

namespace kudaku::client::test {

FakeServer::FakeServer(const dds::Participant& participant, FakeServerOptions options)
    : opt_(options),
      command_topic_(participant),
      feedback_topic_(participant),
      reader_(command_topic_, 16),
      writer_(feedback_topic_) {
  commands_.reserve(1 << 16);
  thread_ = std::thread([this] { loop(); });
}

FakeServer::~FakeServer() {
  stop_.store(true);
  thread_.join();
}

std::vector<kudaku_ToolCommand> FakeServer::commands() const {
  std::lock_guard lock(mutex_);
  return commands_;
}

double FakeServer::wall_force(const FakeServerOptions& o, const kudaku_ToolCommand& c) {
  if (!c.engaged) return 0.0;
  return o.stiffness * std::max(0.0, o.wall_z - c.position[2]);
}

void FakeServer::loop() {
  PeriodicSchedule schedule(monotonic_ns(), opt_.period_ns);
  while (!stop_.load()) {
    schedule.wait();
    const uint64_t tick = tick_.fetch_add(1);
    if (reader_.take_latest_per_key() > 0) {
      std::lock_guard lock(mutex_);
      const auto infos = reader_.latest_info();
      std::size_t i = 0;
      for (const kudaku_ToolCommand& c : reader_.latest()) {
        commands_.push_back(c);
        auto it = current_.find(c.tool_id);
        if (it == current_.end() || c.seq > it->second.seq) {
          current_[c.tool_id] = c;
          // Like the server: the feedback names the writer whose commands it applies.
          if (dds_builtintopic_endpoint_t* ep =
                  dds_get_matched_publication_data(reader_.handle(), infos[i].publication_handle)) {
            std::copy(std::begin(ep->key.v), std::end(ep->key.v), owner_[c.tool_id].begin());
            dds_builtintopic_free_endpoint(ep);
          }
        }
        ++i;
      }
    }
    std::lock_guard lock(mutex_);
    for (const auto& [id, c] : current_) {
      kudaku_ToolFeedback fb{};
      fb.tool_id = id;
      fb.tick = tick;
      fb.applied_seq = c.seq;
      fb.applied_client_time_ns = c.client_time_ns;
      fb.server_time_ns = monotonic_ns();
      fb.force[2] = wall_force(opt_, c);
      fb.contact_count = fb.force[2] > 0 ? 1u : 0u;
      fb.flags = c.engaged ? 0u : kudaku_TOOL_FLAG_DISENGAGED;
      const auto& owner = owner_[id];
      std::copy(owner.begin(), owner.end(), std::begin(fb.owner));
      if (writer_.write(fb) == DDS_RETCODE_OK) written_.fetch_add(1);
    }
  }
}

}  // namespace kudaku::client::test
