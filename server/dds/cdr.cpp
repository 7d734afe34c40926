#include "dds/cdr.hpp"

#include <dds/ddsi/ddsi_cdrstream.h>

#include <bit>
#include <cstdio>
#include <cstring>
#include <vector>

namespace kudaku::dds {

bool decode_cdr(std::span<const std::uint8_t> bytes, const dds_topic_descriptor_t& descriptor,
                void* sample, std::string& error) {
  if (bytes.size() < 4) {
    error = "shorter than the 4-byte encapsulation header (" + std::to_string(bytes.size()) +
            " bytes)";
    return false;
  }
  // The representation identifier is big-endian: 0x0000/0x0001 plain CDR (XCDR1) big/little
  // endian, 0x0002/0x0003 parameter list (XCDR1), 0x0006..0x000b the XCDR2 forms; odd = little.
  const unsigned id = (static_cast<unsigned>(bytes[0]) << 8) | bytes[1];
  std::uint32_t xcdr;
  if (id <= 0x0003)
    xcdr = 1;
  else if (id >= 0x0006 && id <= 0x000b)
    xcdr = 2;
  else {
    char text[64];
    std::snprintf(text, sizeof text, "unknown encapsulation identifier 0x%04x", id);
    error = text;
    return false;
  }
  // Every kudaku type has a field, so a message that ends with its header holds none (and an
  // empty body would hand Cyclone a null buffer).
  if (bytes.size() == 4) {
    error = "no CDR body after the 4-byte encapsulation header";
    return false;
  }
  const bool little = (id & 1u) != 0;
  const bool swap = little != (std::endian::native == std::endian::little);
  // Normalising works in place (it swaps bytes and checks every length against the size).
  std::vector<char> body(bytes.begin() + 4, bytes.end());
  const auto size = static_cast<std::uint32_t>(body.size());
  std::uint32_t offset = 0;
  if (dds_stream_normalize_data(body.data(), &offset, size, swap, xcdr, descriptor.m_ops) ==
      nullptr) {
    error = "malformed " + std::string(descriptor.m_typename) + " (" + std::to_string(size) +
            "-byte body, XCDR" + std::to_string(xcdr) + ")";
    return false;
  }
  // An @appendable type (XCDR2, its ops begin with DLC) whose DHEADER ends before its last member:
  // the normaliser accepts it (an older, shorter version of the type may send that), but
  // Cyclone 0.10.2's dds_stream_read then fills the missing members with defaults, and for a
  // missing member of a nested @appendable type (LoopStats' DurationHistogram and DropCounts)
  // it meets that type's DLC in dds_stream_skip_default and calls abort(). kudaku's types never
  // grow by appending (a change bumps PROTOCOL_VERSION), so a sample without all its members
  // comes from no kudaku program: refused. The check normalises the DHEADER's content once more
  // with the type's member list alone (ops + 1: the same instructions without the DLC, their
  // relative jumps unchanged), which requires every member to be there. The nested @appendable
  // types (DurationHistogram, DropCounts) hold no @appendable member themselves, so a nested
  // DHEADER that leaves members out is harmless (Cyclone sets them to zero).
  if (xcdr == 2 && DDS_OP(descriptor.m_ops[0]) == DDS_OP_DLC) {
    std::uint32_t members_size = 0;
    std::memcpy(&members_size, body.data(), sizeof members_size);  // normalised: native order
    bool whole = members_size > 0 && members_size <= size - 4;
    if (whole) {
      std::vector<char> members(body.begin() + 4, body.begin() + 4 + members_size);
      std::uint32_t at = 0;
      whole = dds_stream_normalize_data(members.data(), &at, members_size, false, xcdr,
                                        descriptor.m_ops + 1) != nullptr;
    }
    if (!whole) {
      error = "malformed " + std::string(descriptor.m_typename) + ": its DHEADER (" +
              std::to_string(members_size) + " bytes) leaves members of the type out";
      return false;
    }
  }
  dds_istream_t is;
  dds_istream_init(&is, size, body.data(), xcdr);
  dds_stream_read(&is, static_cast<char*>(sample), descriptor.m_ops);
  dds_istream_fini(&is);
  return true;
}

}  // namespace kudaku::dds
