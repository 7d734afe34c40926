// A LoopStats reader that deserialises what it takes (dds::Reader<kudaku_LoopStats>, dds_take: the
// way a client with a typed reader reads a topic), for tests/recording's hostile-LoopStats test.
// Usage: typed_loopstats_reader DOMAIN SECONDS. Prints how many samples it took and exits 0, or
// dies where Cyclone dies on what it took.
#include <cstdio>
#include <cstdlib>

#include "dds/kudaku_dds.hpp"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: typed_loopstats_reader DOMAIN SECONDS\n");
    return 1;
  }
  const auto domain = static_cast<dds_domainid_t>(std::atoi(argv[1]));
  const double seconds = std::atof(argv[2]);
  namespace kd = kudaku::dds;
  kd::Domain dom(domain, kd::loopback_config());
  kd::Participant participant(dom);
  kd::Topic<kudaku_LoopStats> topic(participant);
  kd::Reader<kudaku_LoopStats> reader(topic);
  long taken = 0;
  const dds_time_t end = dds_time() + static_cast<dds_duration_t>(seconds * 1e9);
  while (dds_time() < end) {
    (void)reader.wait(DDS_MSECS(50));
    const dds_return_t n = reader.take_latest_per_key();
    if (n > 0) taken += n;
  }
  std::printf("typed_loopstats_reader: %ld samples\n", taken);
  return 0;
}
