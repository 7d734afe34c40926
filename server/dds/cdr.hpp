// Decoding of serialized samples outside a reader: the bytes kudaku-record stores in an MCAP
// Message (a 4-byte encapsulation header, then the CDR body), turned back into the generated C
// type by Cyclone's own stream functions, so the offline runner (kudaku-sim --verify) reads a
// recording exactly as a DDS reader would, without creating a participant.
#pragma once

#include "dds/sample.hpp"
#include "dds/topic_traits.hpp"

#include <cstdint>
#include <span>
#include <string>

namespace kudaku::dds {

/// Decodes `bytes` (encapsulation header + CDR, XCDR1 or XCDR2, either byte order) into
/// `sample`, a zero-initialised or previously decoded sample of the type of `descriptor`. The
/// body is validated first (lengths, bounds, enum and boolean values); on malformed input it
/// returns false with the reason in `error` and leaves `sample` untouched.
bool decode_cdr(std::span<const std::uint8_t> bytes, const dds_topic_descriptor_t& descriptor,
                void* sample, std::string& error);

/// decode_cdr() into an owning Sample<T>.
template <TopicType T>
bool decode(std::span<const std::uint8_t> bytes, Sample<T>& sample, std::string& error) {
  return decode_cdr(bytes, *TopicTraits<T>::descriptor, &sample.get(), error);
}

}  // namespace kudaku::dds
