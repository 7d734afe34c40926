#include "kudaku_client/control.hpp"

#include <unistd.h>

#include <cstring>
#include <stdexcept>

#include "kudaku_client/clock.hpp"

namespace kudaku::client {

namespace {

template <std::size_t N>
void copy_bounded(char (&out)[N], std::string_view text) {
  const std::size_t n = text.size() < N - 1 ? text.size() : N - 1;
  std::memcpy(out, text.data(), n);
  out[n] = '\0';
}

std::uint32_t matched(dds_entity_t entity, bool writer) {
  if (writer) {
    dds_publication_matched_status_t s{};
    return dds_get_publication_matched_status(entity, &s) == DDS_RETCODE_OK ? s.current_count : 0;
  }
  dds_subscription_matched_status_t s{};
  return dds_get_subscription_matched_status(entity, &s) == DDS_RETCODE_OK ? s.current_count : 0;
}

}  // namespace

std::string unique_client_id(std::string_view prefix) {
  char host[64] = "host";
  (void)gethostname(host, sizeof host - 1);
  return std::string(prefix) + "-" + host + "-" + std::to_string(static_cast<long long>(getpid()));
}

ControlClient::ControlClient(const dds::Participant& participant, std::string client_id)
    : client_id_(std::move(client_id)),
      // Request ids must keep increasing across runs of a client id the server remembers; the
      // pid in the id makes it new per process, the clock keeps it increasing within one.
      next_request_id_(static_cast<std::uint64_t>(monotonic_ns() / 1000)),
      req_topic_(participant),
      reply_topic_(participant),
      writer_(req_topic_),
      reader_(reply_topic_, 16) {
  if (client_id_.size() > 63)
    throw std::runtime_error("control client id '" + client_id_ + "' is longer than 63 bytes");
}

bool ControlClient::server_matched() const {
  return matched(writer_.handle(), true) > 0 && matched(reader_.handle(), false) > 0;
}

ControlReply ControlClient::request(kudaku_ControlCommand command, std::string_view argument,
                                    std::string_view value, double timeout_s,
                                    const std::function<void()>& idle) {
  kudaku_SimControlRequest req{};
  copy_bounded(req.client_id, client_id_);
  req.request_id = next_request_id_++;
  req.command = command;
  copy_bounded(req.argument, argument);
  copy_bounded(req.value, value);

  const std::int64_t deadline = monotonic_ns() + static_cast<std::int64_t>(timeout_s * 1e9);
  std::int64_t next_send = 0;
  while (monotonic_ns() < deadline) {
    if (monotonic_ns() >= next_send) {
      dds::check(writer_.write(req), "dds_write", "kudaku/SimControlRequest");
      next_send = monotonic_ns() + 1'000'000'000;
    }
    kudaku_SimControlReply replies[16]{};
    void* ptrs[16];
    dds_sample_info_t infos[16];
    for (int i = 0; i < 16; ++i) ptrs[i] = &replies[i];
    const dds_return_t n = dds_take(reader_.handle(), ptrs, infos, 16, 16);
    for (dds_return_t i = 0; i < n; ++i) {
      const kudaku_SimControlReply& r = replies[i];
      if (!infos[i].valid_data || client_id_ != r.client_id || r.request_id != req.request_id)
        continue;
      return ControlReply{r.ok, r.effective_tick, r.generation, r.message};
    }
    if (idle) idle();
    sleep_until_ns(monotonic_ns() + 20'000'000);
  }
  throw std::runtime_error("no reply from the server to control request " +
                           std::to_string(req.request_id) + " within " +
                           std::to_string(timeout_s) + " s");
}

}  // namespace kudaku::client
