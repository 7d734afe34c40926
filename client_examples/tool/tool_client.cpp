#include "tool/tool_client.hpp"

#include "kudaku_client/clock.hpp"
#include "kudaku_client/ownership.hpp"
#include "kudaku_client/signals.hpp"

#include <atomic>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <cstring>
#include <mutex>
#include <string>
#include <thread>

namespace kudaku::tool {

namespace kd = kudaku::dds;
using client::monotonic_ns;

namespace {

// What the status line shows; written by the loop and the receiver, read by the status thread.
struct Live {
  std::mutex mutex;
  FeedbackStats feedback;
  uint64_t deadline_missed = 0;
  Vec3 commanded{};
  bool engaged = false;
  bool ours = false;  // the newest feedback names this writer as the tool's owner
  const char* phase = "";
  double t = 0;
};

void draw_status(std::FILE* out, Live& live, uint64_t& last_count, int64_t& last_ns,
                 uint32_t tool_id) {
  const int64_t now = monotonic_ns();
  char line[320];
  {
    std::lock_guard lock(live.mutex);
    const FeedbackStats& f = live.feedback;
    const uint64_t count = f.received();
    const double dt = static_cast<double>(now - last_ns) * 1e-9;
    const double rate = dt > 0 ? static_cast<double>(count - last_count) / dt : 0.0;
    last_count = count;
    last_ns = now;
    const Vec3 p = live.commanded;
    int n = std::snprintf(line, sizeof line, "t %7.2f s  %-9.9s tool %u  pos (%+.4f %+.4f %+.4f) m%s",
                          live.t, live.phase, tool_id, p.x, p.y, p.z, live.engaged ? "" : " [off]");
    if (count == 0) {
      std::snprintf(line + n, sizeof line - static_cast<std::size_t>(n), "  | waiting for feedback");
    } else {
      const kudaku_ToolFeedback& fb = f.last();
      // What the device renders: the force only when it owns the tool.
      const double k = live.ours ? 1.0 : 0.0;
      const double fx = k * fb.force[0], fy = k * fb.force[1], fz = k * fb.force[2];
      const double mag = std::sqrt(fx * fx + fy * fy + fz * fz);
      std::snprintf(line + n, sizeof line - static_cast<std::size_t>(n),
                    "  | F (%+.2f %+.2f %+.2f) |F| %5.2f N  contacts %3u  fb %4.0f Hz  lat %5.0f us%s%s%s",
                    fx, fy, fz, mag, fb.contact_count, rate,
                    static_cast<double>(f.last_latency_ns()) * 1e-3, live.ours ? "" : "  [not owner]",
                    fb.flags ? "  " : "", flag_string(fb.flags).c_str());
    }
  }
  std::fprintf(out, "\r%s\033[K", line);
  std::fflush(out);
}

}  // namespace

RunSummary run_tool(const kd::Participant& participant, const ToolOptions& opt,
                    PoseSource& source) {
  if (!(opt.rate_hz > 0) || opt.rate_hz > 10000)
    throw std::invalid_argument("--rate must be in (0, 10000] Hz");
  const kd::Topic<kudaku_ToolCommand> command_topic(participant);
  const kd::Topic<kudaku_ToolFeedback> feedback_topic(participant);
  // Preset "command": best-effort keep-last-1, offers the 20 ms deadline the server requests.
  kd::Writer<kudaku_ToolCommand> writer(command_topic);
  // Preset "feedback": requests the server's 5 ms deadline. Capacity: tools served at once.
  kd::Reader<kudaku_ToolFeedback> reader(feedback_topic, 64);

  kudaku_ToolCommand key{};
  key.tool_id = opt.tool_id;
  writer.register_instance(key);
  // The server names the owner of the tool in every feedback: ours is this writer.
  const client::Guid my_guid = client::guid_of(writer.handle());

  if (opt.wait_server_s > 0 &&
      !writer.wait_for_readers(1, static_cast<dds_duration_t>(opt.wait_server_s * 1e9))) {
    throw NoServerError("no kudaku-server is reading kudaku/ToolCommand in domain " +
                        std::to_string(participant.domain_id()) + " after " +
                        std::to_string(static_cast<int>(opt.wait_server_s)) +
                        " s: is it running, with the same --domain and DDS configuration?");
  }

  Live live;
  std::atomic<uint64_t> last_sent_seq{0};
  std::atomic<bool> stop_threads{false};

  std::thread receiver([&] {
    while (!stop_threads.load()) {
      if (reader.wait(DDS_MSECS(50)) < 0) break;
      if (reader.take_latest_per_key() <= 0) continue;
      const int64_t now = monotonic_ns();  // after the take: never before the sample arrived
      dds_requested_deadline_missed_status_t dm{};
      reader.requested_deadline_missed(dm);
      std::lock_guard lock(live.mutex);
      live.deadline_missed += dm.total_count_change;
      for (const kudaku_ToolFeedback& fb : reader.latest()) {
        if (fb.tool_id != opt.tool_id) continue;
        const bool ours = client::owns(fb, my_guid);
        live.feedback.add(fb, now, last_sent_seq.load(), ours);
        live.ours = ours;
      }
    }
  });

  std::mutex status_mutex;
  std::condition_variable status_cv;
  std::thread status;
  if (opt.status != nullptr) {
    status = std::thread([&] {
      uint64_t last_count = 0;
      int64_t last_ns = monotonic_ns();
      std::unique_lock lock(status_mutex);
      while (!stop_threads.load()) {
        status_cv.wait_for(lock, std::chrono::milliseconds(100));
        if (stop_threads.load()) break;
        draw_status(opt.status, live, last_count, last_ns, opt.tool_id);
      }
      draw_status(opt.status, live, last_count, last_ns, opt.tool_id);
      std::fputc('\n', opt.status);
    });
  }

  RunSummary summary;
  summary.tool_id = opt.tool_id;
  summary.motion = source.describe();
  summary.rate_hz = opt.rate_hz;
  summary.stdin_mode = source.is_stdin();

  CommandCounters& cc = summary.commands;
  kudaku_ToolCommand cmd{};
  cmd.tool_id = opt.tool_id;
  cmd.orientation[0] = 1.0;
  auto send = [&](bool engaged) {
    cmd.seq = cc.last_seq + 1;
    cmd.engaged = engaged;
    cmd.client_time_ns = monotonic_ns();
    last_sent_seq.store(cmd.seq);  // before the write: its echo may arrive before write returns
    if (writer.write(cmd) != DDS_RETCODE_OK) {
      ++cc.write_errors;
      return;
    }
    cc.last_seq = cmd.seq;
    if (cc.sent == 0) cc.first_ns = cmd.client_time_ns;
    cc.last_ns = cmd.client_time_ns;
    ++cc.sent;
    if (!engaged) ++cc.disengaged;
  };

  const auto period_ns = static_cast<int64_t>(std::llround(1e9 / opt.rate_hz));
  const int64_t t0 = monotonic_ns();
  client::PeriodicSchedule schedule(t0, period_ns);
  std::string end_reason;
  bool sent_any = false;
  for (;;) {
    schedule.wait();
    const int64_t now = monotonic_ns();
    const double t = static_cast<double>(now - t0) * 1e-9;
    if (client::stop_requested()) {
      const int sig = client::stop_signal();
      end_reason = sig ? std::string("interrupted (") + (sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : "signal") + ")"
                       : "stopped";
      summary.interrupted = true;
      break;
    }
    if (t >= opt.duration_s) {
      end_reason = "duration reached";
      break;
    }
    const SourceSample s = source.next(t, now);
    if (s.done) {
      end_reason = source.is_stdin() ? "end of input" : "motion finished";
      if (s.valid) {
        cmd.position[0] = s.position.x;
        cmd.position[1] = s.position.y;
        cmd.position[2] = s.position.z;
      }
      break;
    }
    if (s.valid) {
      cmd.position[0] = s.position.x;
      cmd.position[1] = s.position.y;
      cmd.position[2] = s.position.z;
      cmd.orientation[0] = s.orientation.w;
      cmd.orientation[1] = s.orientation.x;
      cmd.orientation[2] = s.orientation.y;
      cmd.orientation[3] = s.orientation.z;
      const bool engaged = s.engaged && opt.engaged && t < opt.disengage_after_s;
      send(engaged);
      sent_any = true;
      std::lock_guard lock(live.mutex);
      live.commanded = s.position;
      live.engaged = engaged;
    }
    std::lock_guard lock(live.mutex);
    live.phase = s.phase;
    live.t = t;
  }
  cc.skipped_deadlines = schedule.skipped();

  // One final disengaged command at the last pose: the server outputs zero force at once,
  // instead of waiting for its watchdog.
  if (sent_any) send(false);
  {
    std::lock_guard lock(live.mutex);
    live.engaged = false;
    live.phase = "stopped";
  }
  if (opt.drain_s > 0) client::sleep_until_ns(monotonic_ns() + static_cast<int64_t>(opt.drain_s * 1e9));

  stop_threads.store(true);
  status_cv.notify_all();
  receiver.join();
  if (status.joinable()) status.join();
  source.stop();

  summary.end_reason = end_reason;
  summary.feedback = live.feedback;
  summary.feedback_deadline_missed = live.deadline_missed;
  summary.stdin_counters = source.counters();
  return summary;
}

}  // namespace kudaku::tool
