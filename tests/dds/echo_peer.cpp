// dds_echo_peer: the other process of test_loopback_process.cpp. A stand-in server: answers
// every ToolCommand with a ToolFeedback derived from it, and exits once the client's command
// writer goes away (or after a timeout, so it can never outlive a crashed test).
//
//   dds_echo_peer <domain id> <config uri> <timeout seconds>
#include "dds/kudaku_dds.hpp"

#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <exception>

namespace kd = kudaku::dds;

namespace {

int64_t monotonic_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// The feedback the test expects for `c`; the test computes the same expressions.
kudaku_ToolFeedback echo(const kudaku_ToolCommand& c) {
  kudaku_ToolFeedback fb{};
  fb.tool_id = c.tool_id;
  fb.tick = c.seq;
  fb.applied_seq = c.seq;
  fb.applied_client_time_ns = c.client_time_ns;
  fb.server_time_ns = monotonic_ns();
  for (int i = 0; i < 3; ++i) {
    fb.force[i] = -100.0 * c.position[i];
    fb.torque[i] = c.orientation[i + 1];
  }
  fb.contact_count = 1;
  fb.flags = c.engaged ? 0u : kudaku_TOOL_FLAG_DISENGAGED;
  return fb;
}

int run(dds_domainid_t domain_id, const char* config, dds_duration_t timeout) {
  const kd::Domain domain(domain_id, config);
  const kd::Participant participant(domain);
  const kd::Topic<kudaku_ToolCommand> command_topic(participant);
  const kd::Topic<kudaku_ToolFeedback> feedback_topic(participant);
  kd::Reader<kudaku_ToolCommand> commands(command_topic);
  kd::Writer<kudaku_ToolFeedback> feedback(feedback_topic);

  if (!commands.wait_for_writers(1, timeout)) {
    std::fprintf(stderr, "dds_echo_peer: no client within the timeout\n");
    return 2;
  }
  const dds_time_t deadline = dds_time() + timeout;
  while (dds_time() < deadline) {
    if (commands.wait(DDS_MSECS(50)) < 0) return 3;
    if (commands.take_latest_per_key() < 0) return 3;
    for (const kudaku_ToolCommand& c : commands.latest())
      if (feedback.write(echo(c)) != DDS_RETCODE_OK) return 3;
    if (commands.matched_writers() == 0) return 0;  // the client is gone: done
  }
  std::fprintf(stderr, "dds_echo_peer: timed out\n");
  return 4;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: dds_echo_peer <domain id> <config uri> <timeout seconds>\n");
    return 64;
  }
  try {
    return run(static_cast<dds_domainid_t>(std::atoi(argv[1])), argv[2],
               DDS_SECS(std::atoi(argv[3])));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dds_echo_peer: %s\n", e.what());
    return 5;
  }
}
