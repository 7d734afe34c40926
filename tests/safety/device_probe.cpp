// device_probe: a haptic device for the fault tests, as a process of its own (so a test can
// kill -9 it, or run it in another network namespace). Sends one pose at 1 kHz (absolute
// deadlines) and records every ToolFeedback of its tool: receive time, tick, |force|, flags and
// whether the feedback names its writer as the owner (then |force| is what the device renders).
// At the end (--duration, SIGINT or SIGTERM) writes them as CSV.
//   device_probe --domain D --dds-config FILE --tool 1 --pose x,y,z --duration S --csv FILE
#include <signal.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <string>
#include <stdexcept>
#include <thread>
#include <vector>

#include "dds/kudaku_dds.hpp"
#include "rt/periodic_clock.hpp"

namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) { g_stop.store(true); }

struct Row {
  std::int64_t recv_ns;
  std::uint64_t tick;
  double force;
  std::uint32_t flags;
  bool ours;
  std::uint64_t applied_seq;
};

}  // namespace

int run(int argc, char** argv);

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "device_probe: %s\n", e.what());
    return 3;
  }
}

int run(int argc, char** argv) {
  namespace kd = kudaku::dds;
  int domain = 0;
  std::string config, csv;
  std::uint32_t tool = 1;
  double pose[3] = {0.0021, -0.0013, 0.07};
  double duration = 10;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--domain") domain = std::atoi(v.c_str());
    else if (a == "--dds-config") config = v;
    else if (a == "--tool") tool = static_cast<std::uint32_t>(std::atoi(v.c_str()));
    else if (a == "--duration") duration = std::atof(v.c_str());
    else if (a == "--csv") csv = v;
    else if (a == "--pose") std::sscanf(v.c_str(), "%lf,%lf,%lf", &pose[0], &pose[1], &pose[2]);
  }
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);

  kd::Domain dom(domain, kd::config_file_uri(config));
  kd::Participant participant(dom);
  kd::Topic<kudaku_ToolCommand> cmd_topic(participant);
  kd::Topic<kudaku_ToolFeedback> fb_topic(participant);
  kd::Writer<kudaku_ToolCommand> writer(cmd_topic);
  // Every sample kept until taken: the record is complete unless the network lost one.
  kd::Reader<kudaku_ToolFeedback> reader(
      fb_topic, kd::Qos(kd::preset_qos(kd::QosPreset::kFeedback)).deadline(DDS_INFINITY).keep_last(4096),
      4096);
  dds_guid_t g{};
  dds_get_guid(writer.handle(), &g);

  std::mutex mutex;
  std::vector<Row> rows;
  rows.reserve(static_cast<std::size_t>(duration * 1000 * 1.2) + 10000);
  std::thread receiver([&] {
    std::vector<kudaku_ToolFeedback> buf(256);
    std::vector<void*> ptrs(256);
    std::vector<dds_sample_info_t> infos(256);
    for (std::size_t i = 0; i < buf.size(); ++i) ptrs[i] = &buf[i];
    while (!g_stop.load()) {
      reader.wait(DDS_MSECS(20));
      for (;;) {
        const dds_return_t n = dds_take(reader.handle(), ptrs.data(), infos.data(), 256, 256);
        if (n <= 0) break;
        const std::int64_t now = kudaku::rt::monotonic_ns();
        std::lock_guard<std::mutex> lock(mutex);
        for (dds_return_t i = 0; i < n; ++i) {
          const kudaku_ToolFeedback& f = buf[static_cast<std::size_t>(i)];
          if (!infos[static_cast<std::size_t>(i)].valid_data || f.tool_id != tool) continue;
          const bool ours = std::memcmp(f.owner, g.v, 16) == 0;
          rows.push_back({now, f.tick, std::sqrt(f.force[0] * f.force[0] + f.force[1] * f.force[1] + f.force[2] * f.force[2]),
                          f.flags, ours, f.applied_seq});
        }
      }
    }
  });

  kudaku_ToolCommand c{};
  c.tool_id = tool;
  for (int i = 0; i < 3; ++i) c.position[i] = pose[i];
  c.orientation[0] = 1;
  c.engaged = true;
  kudaku::rt::PeriodicClock clock(1'000'000);
  clock.start_now();
  const std::int64_t end = kudaku::rt::monotonic_ns() + static_cast<std::int64_t>(duration * 1e9);
  std::printf("device_probe: writer ");
  for (std::uint8_t b : g.v) std::printf("%02x", b);
  std::printf("\n");
  std::fflush(stdout);
  while (!g_stop.load() && kudaku::rt::monotonic_ns() < end) {
    clock.wait();
    ++c.seq;
    c.client_time_ns = kudaku::rt::monotonic_ns();
    writer.write(c);
  }
  g_stop.store(true);
  receiver.join();
  if (!csv.empty()) {
    std::FILE* f = std::fopen(csv.c_str(), "w");
    if (f == nullptr) return 2;
    std::fprintf(f, "recv_ns,tick,force,flags,ours,applied_seq\n");
    for (const Row& r : rows)
      std::fprintf(f, "%lld,%llu,%.6f,%u,%d,%llu\n", static_cast<long long>(r.recv_ns),
                   static_cast<unsigned long long>(r.tick), r.force, r.flags, r.ours ? 1 : 0,
                   static_cast<unsigned long long>(r.applied_seq));
    std::fclose(f);
  }
  return 0;
}
