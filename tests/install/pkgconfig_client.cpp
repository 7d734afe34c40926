// A client built with nothing but `pkg-config --cflags --libs kudaku` (tests/install): the
// generated types, the DDS layer and the client helpers link, and a topic is created.
#include <cstdio>
#include <cstdlib>

#include "dds/kudaku_dds.hpp"
#include "kudaku.h"
#include "kudaku_client/clock.hpp"

int main(int argc, char** argv) {
  const int domain = argc > 1 ? std::atoi(argv[1]) : 0;
  kudaku::dds::Domain d(domain, kudaku::dds::loopback_config());
  kudaku::dds::Participant participant(d);
  const kudaku::dds::Topic<kudaku_ToolCommand> topic(participant);
  kudaku::dds::Writer<kudaku_ToolCommand> writer(topic);
  std::printf("%s on domain %d at %lld ns\n", kudaku_TOPIC_TOOL_COMMAND, domain,
              static_cast<long long>(kudaku::client::monotonic_ns()));
  return 0;
}
