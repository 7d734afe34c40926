// Where kudaku-tool's poses come from: a scripted Motion, or poses read from a file descriptor
// (stdin) by a background thread. The 1 kHz loop calls next() once per tick; it never blocks.
#pragma once

#include "tool/motion.hpp"
#include "tool/pose_parser.hpp"
#include "tool/summary.hpp"

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

namespace kudaku::tool {

struct SourceSample {
  bool valid = false;     // false: nothing to send yet (e.g. no stdin line so far)
  Vec3 position;
  Quat orientation;
  bool engaged = true;
  bool done = false;      // the source has ended; nothing more to send
  const char* phase = "";
};

class PoseSource {
 public:
  virtual ~PoseSource() = default;
  /// The pose at `t` [s] since the run started, `now_ns` its CLOCK_MONOTONIC time. Non-blocking.
  virtual SourceSample next(double t, int64_t now_ns) = 0;
  virtual std::string describe() const = 0;
  virtual bool is_stdin() const { return false; }
  virtual StdinCounters counters() const { return {}; }
  /// Stops any background work (idempotent).
  virtual void stop() {}
};

/// A scripted motion.
class MotionSource final : public PoseSource {
 public:
  explicit MotionSource(std::unique_ptr<Motion> motion) : motion_(std::move(motion)) {}
  SourceSample next(double t, int64_t) override;
  std::string describe() const override { return motion_->describe(); }
  const Motion& motion() const { return *motion_; }

 private:
  std::unique_ptr<Motion> motion_;
};

struct StdinOptions {
  /// latest: each tick sends the newest line read (for a live driver at any rate).
  /// paced: each tick consumes one line, in order (to replay a recorded trajectory at the rate).
  enum class Pacing { kLatest, kPaced };
  Pacing pacing = Pacing::kLatest;
  /// While the input is open and no new line arrived for this long [ns], commands go out
  /// disengaged (a stalled driver must not leave the tool pushing). 0: never.
  int64_t stale_after_ns = 100'000'000;
  double scale = 1.0;            // position = scale * (x, y, z) + offset [m]
  Vec3 offset{};
  Quat default_orientation{};    // for lines without a quaternion
  std::size_t paced_queue = 4096;  // paced: lines buffered ahead (the reader then waits)
  /// Bad-line reports ("stdin:12: ..."); default: spdlog warn.
  std::function<void(const std::string&)> report;
};

/// Reads poses from `fd` (not owned) on a thread, with poll() so stop() ends it promptly.
class StdinSource final : public PoseSource {
 public:
  StdinSource(int fd, StdinOptions options);
  ~StdinSource() override;

  SourceSample next(double t, int64_t now_ns) override;
  std::string describe() const override;
  bool is_stdin() const override { return true; }
  StdinCounters counters() const override;
  void stop() override;

 private:
  void read_loop();
  void handle_line(std::string_view line, int64_t now_ns);

  int fd_;
  StdinOptions opt_;
  mutable std::mutex mutex_;
  std::condition_variable space_;
  std::deque<StdinPose> queue_;        // paced
  StdinPose latest_{};                 // latest mode: newest line; paced: current
  bool have_pose_ = false;
  bool delivered_ = false;             // latest mode: the newest pose has been sent once
  int64_t last_line_ns_ = 0;
  bool eof_ = false;
  StdinCounters counters_{};
  uint64_t reported_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace kudaku::tool
