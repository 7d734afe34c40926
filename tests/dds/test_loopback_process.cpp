// Two processes over the loopback configuration of config/cyclonedds.xml: discovery over
// unicast 127.0.0.1, serialisation over a real socket, and the QoS presets matching across
// processes. The peer is tests/dds/echo_peer.cpp.
#include "alloc_probe.hpp"
#include "fixture.hpp"

#include <gtest/gtest.h>

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <cstdio>
#include <optional>
#include <string>
#include <thread>

extern char** environ;

namespace kudaku::dds::test {
namespace {

// A child process that is killed if the test ends before it exits.
class ChildProcess {
 public:
  explicit ChildProcess(std::initializer_list<std::string> args) {
    std::vector<std::string> a(args);
    std::vector<char*> argv;
    for (std::string& s : a) argv.push_back(s.data());
    argv.push_back(nullptr);
    spawn_rc_ = posix_spawn(&pid_, argv[0], nullptr, nullptr, argv.data(), environ);
  }
  ~ChildProcess() {
    if (running()) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  bool started() const { return spawn_rc_ == 0; }
  bool running() const { return started() && !exit_status_; }

  /// Waits up to `timeout` for the child to exit; returns its exit status (or nothing).
  std::optional<int> wait_exit(dds_duration_t timeout) {
    const dds_time_t deadline = dds_time() + timeout;
    while (running()) {
      int status = 0;
      const pid_t r = ::waitpid(pid_, &status, WNOHANG);
      if (r == pid_) {
        exit_status_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        break;
      }
      if (dds_time() >= deadline) break;
      // Nothing to wait on for another process's exit but time; the loop ends on the condition.
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return exit_status_;
  }

 private:
  pid_t pid_ = 0;
  int spawn_rc_ = -1;
  std::optional<int> exit_status_;
};

kudaku_ToolCommand command(uint64_t seq) {
  kudaku_ToolCommand c{};
  c.tool_id = 7;
  c.seq = seq;
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  c.client_time_ns = static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
  c.position[0] = 0.001 * static_cast<double>(seq);
  c.position[1] = -0.25;
  c.position[2] = 0.5;
  c.orientation[0] = 0.5;
  c.orientation[1] = 0.5;
  c.orientation[2] = -0.5;
  c.orientation[3] = 0.5;
  c.engaged = true;
  return c;
}

TEST(DdsLoopback, ToolCommandRoundTripsThroughAnotherProcess) {
  const dds_domainid_t domain_id = id(TestDomain::kCrossProcess);
  const std::string config = config_file_uri(KUDAKU_CYCLONEDDS_XML);
  const Domain domain(domain_id, config);
  const Participant participant(domain);
  const Topic<kudaku_ToolCommand> command_topic(participant);
  const Topic<kudaku_ToolFeedback> feedback_topic(participant);
  std::optional<Writer<kudaku_ToolCommand>> commands(std::in_place, command_topic);
  Reader<kudaku_ToolFeedback> feedback(feedback_topic);

  ChildProcess peer({KUDAKU_DDS_ECHO_PEER, std::to_string(domain_id), config, "60"});
  ASSERT_TRUE(peer.started());
  ASSERT_TRUE(commands->wait_for_readers(1, kWaitTimeout)) << "peer's reader not discovered";
  ASSERT_TRUE(feedback.wait_for_writers(1, kWaitTimeout)) << "peer's writer not discovered";

  // Best-effort: commands sent before the peer has discovered our writer are dropped by it, so
  // keep sending (as a 1 kHz client would) until the first echo comes back.
  uint64_t seq = 0;
  kudaku_ToolFeedback fb{};
  bool echoed = false;
  const dds_time_t deadline = dds_time() + kWaitTimeout;
  while (!echoed && dds_time() < deadline) {
    ASSERT_EQ(commands->write(command(++seq)), DDS_RETCODE_OK);
    if (feedback.wait(DDS_MSECS(20)) > 0) echoed = feedback.take_latest(fb) == 1;
  }
  ASSERT_TRUE(echoed) << "no feedback from the peer after " << seq << " commands";

  // The echo names the command it answers; recompute what the peer derived from it.
  ASSERT_GE(fb.applied_seq, 1u);
  ASSERT_LE(fb.applied_seq, seq);
  const kudaku_ToolCommand sent = command(fb.applied_seq);
  EXPECT_EQ(fb.tool_id, 7u);
  EXPECT_EQ(fb.tick, fb.applied_seq);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(fb.force[i], -100.0 * sent.position[i]) << i;
    EXPECT_EQ(fb.torque[i], sent.orientation[i + 1]) << i;
  }
  EXPECT_EQ(fb.contact_count, 1u);
  EXPECT_EQ(fb.flags, 0u);
  EXPECT_GT(fb.server_time_ns, 0);
  EXPECT_GT(fb.applied_client_time_ns, 0);

  // Heap use of a write whose only reader is in another process, and of taking what arrives
  // from it: the two calls the server's tick makes. Reported (the socket path may grow an
  // internal pool now and then, so this is a measurement, not a guard; test_hot_path.cpp
  // guards the in-process path).
  constexpr int kWarmup = 200;
  constexpr int kWrites = 1000;
  AllocCounts write_total;
  AllocCounts take_total;
  int taken = 0;
  for (int i = 0; i < kWarmup + kWrites; ++i) {
    const kudaku_ToolCommand c = command(++seq);
    const bool measured = i >= kWarmup;
    {
      AllocProbe probe;
      ASSERT_EQ(commands->write(c), DDS_RETCODE_OK);
      if (measured) {
        write_total.allocations += probe.counts().allocations;
        write_total.frees += probe.counts().frees;
      }
    }
    {
      AllocProbe probe;
      const dds_return_t n = feedback.take_latest(fb);
      if (measured) {
        take_total.allocations += probe.counts().allocations;
        take_total.frees += probe.counts().frees;
        taken += n > 0 ? 1 : 0;
      }
    }
  }
  std::printf("[alloc] write(ToolCommand), remote reader only: %d calls: %llu allocations, "
              "%llu frees\n",
              kWrites, static_cast<unsigned long long>(write_total.allocations),
              static_cast<unsigned long long>(write_total.frees));
  std::printf("[alloc] take_latest(ToolFeedback from the peer): %d calls, %d with data: "
              "%llu allocations, %llu frees\n",
              kWrites, taken, static_cast<unsigned long long>(take_total.allocations),
              static_cast<unsigned long long>(take_total.frees));
  RecordProperty("remote_write.allocations", std::to_string(write_total.allocations));
  RecordProperty("remote_take.allocations", std::to_string(take_total.allocations));

  // Deleting our writer unmatches the peer's reader, which is its signal to exit cleanly.
  commands.reset();
  const std::optional<int> status = peer.wait_exit(kWaitTimeout);
  ASSERT_TRUE(status.has_value()) << "peer did not exit";
  EXPECT_EQ(*status, 0);
}

}  // namespace
}  // namespace kudaku::dds::test
