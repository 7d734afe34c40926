// Serialises a sample of a kudaku topic type the way a DDS writer would (Cyclone's own
// dds_stream_write, XCDR1 for the @final types, XCDR2 for the @appendable ones), with the
// 4-byte encapsulation header kudaku-record stores: bytes as a reader's dds_takecdr gives them.
#pragma once

#include "dds/topic_traits.hpp"

#include <dds/ddsi/ddsi_cdrstream.h>

#include <cstdint>
#include <vector>

namespace kudaku::test {

template <dds::TopicType T>
std::vector<std::uint8_t> encode_sample(const T& sample) {
  const std::uint32_t xcdr =
      dds_stream_minimum_xcdr_version(dds::TopicTraits<T>::descriptor->m_ops) == 1 ? 1 : 2;
  dds_ostream_t os;
  dds_ostream_init(&os, 0, xcdr);
  dds_stream_write(&os, reinterpret_cast<const char*>(&sample),
                   dds::TopicTraits<T>::descriptor->m_ops);
  const std::uint8_t id = xcdr == 1 ? 0x01 : 0x09;  // CDR_LE / D_CDR2_LE (little-endian host)
  std::vector<std::uint8_t> out = {0x00, id, 0x00, 0x00};
  out.insert(out.end(), os.m_buffer, os.m_buffer + os.m_index);
  dds_ostream_fini(&os);
  return out;
}

}  // namespace kudaku::test
