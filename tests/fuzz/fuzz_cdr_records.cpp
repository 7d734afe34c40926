// libFuzzer target: the decoding of recorded messages (server/dds/cdr.cpp, decode_cdr), with
// which kudaku-sim --verify reads SceneInfo, ToolInput and SimStatus, and kudaku-replay and the
// tests read every topic of a recording. One input = a topic selector byte, then one recorded
// message (encapsulation header + CDR). Decoding either fills the sample or returns false with a
// reason; a decoded sample's sequences and strings lie inside what was allocated for it (the
// sanitizers check every access, and the sample is freed with Cyclone's own free).
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "dds/cdr.hpp"
#include "dds/kudaku_dds.hpp"
#include "fuzz_support.hpp"

namespace {

template <typename T>
void decode_as(std::span<const std::uint8_t> bytes) {
  kudaku::dds::Sample<T> s;
  std::string error;
  if (!kudaku::dds::decode(bytes, s, error)) KUDAKU_FUZZ_CHECK(!error.empty());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::span<const std::uint8_t> bytes(data + 1, size - 1);
  switch (data[0] % 12) {
    case 0: decode_as<kudaku_ToolCommand>(bytes); break;
    case 1: decode_as<kudaku_ToolFeedback>(bytes); break;
    case 2: decode_as<kudaku_BodyTopology>(bytes); break;
    case 3: decode_as<kudaku_BodyState>(bytes); break;
    case 4: decode_as<kudaku_SimStatus>(bytes); break;
    case 5: decode_as<kudaku_SimProfile>(bytes); break;
    case 6: decode_as<kudaku_SimControlRequest>(bytes); break;
    case 7: decode_as<kudaku_SimControlReply>(bytes); break;
    case 8: decode_as<kudaku_SceneInfo>(bytes); break;
    case 9: decode_as<kudaku_ToolInput>(bytes); break;
    // A LoopStats whose DHEADER leaves members out made Cyclone 0.10.2's dds_stream_read
    // abort() (regressions/fuzz_cdr_records/loopstats-short-dheader); decode_cdr refuses it.
    case 10: decode_as<kudaku_LoopStats>(bytes); break;
    case 11: decode_as<kudaku_WorldSnapshot>(bytes); break;
  }
  return 0;
}
