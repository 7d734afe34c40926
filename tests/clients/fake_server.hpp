// A test-only stand-in for kudaku-server: takes ToolCommands and answers, every 1 ms per tool,
// with a ToolFeedback whose force is a virtual wall at z = wall_z (f_z = k * max(0, wall_z - z)),
// zero when disengaged. Runs on its own thread in the test process; records what it took.
#pragma once

#include "dds/kudaku_dds.hpp"

#include <array>
#include <atomic>
#include <cstdint>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

namespace kudaku::client::test {

struct FakeServerOptions {
  double stiffness = 500.0;    // [N/m]
  double wall_z = 0.0;         // [m]
  int64_t period_ns = 1'000'000;
};

class FakeServer {
 public:
  FakeServer(const dds::Participant& participant, FakeServerOptions options = {});
  ~FakeServer();
  FakeServer(const FakeServer&) = delete;
  FakeServer& operator=(const FakeServer&) = delete;

  /// Every command taken (newest per tool per tick), in order.
  std::vector<kudaku_ToolCommand> commands() const;
  uint64_t feedback_written() const { return written_.load(); }
  uint64_t ticks() const { return tick_.load(); }
  /// The feedback force for a command (what the fake writes).
  static double wall_force(const FakeServerOptions& o, const kudaku_ToolCommand& c);

  /// Waits until the server's command reader matched `count` writers (a client appeared).
  bool wait_for_client(uint32_t count, dds_duration_t timeout) const {
    return reader_.wait_for_writers(count, timeout);
  }

 private:
  void loop();

  FakeServerOptions opt_;
  dds::Topic<kudaku_ToolCommand> command_topic_;
  dds::Topic<kudaku_ToolFeedback> feedback_topic_;
  dds::Reader<kudaku_ToolCommand> reader_;
  dds::Writer<kudaku_ToolFeedback> writer_;
  mutable std::mutex mutex_;
  std::vector<kudaku_ToolCommand> commands_;
  std::map<uint32_t, kudaku_ToolCommand> current_;
  std::map<uint32_t, std::array<uint8_t, 16>> owner_;  // GUID of the writer of current_
  std::atomic<uint64_t> written_{0};
  std::atomic<uint64_t> tick_{0};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace kudaku::client::test
