// kudaku's RAII layer over the Cyclone DDS C API: include this one header.
//
//   Domain       explicitly configured domain (XML string or file:// URI)      domain.hpp
//   Participant  domain participant (Domain's config, else CYCLONEDDS_URI)     domain.hpp
//   Topic<T>     topic of a generated type; name/descriptor/preset in traits   topic.hpp
//   Writer<T>    write / dispose / offered-deadline status                     writer.hpp
//   Reader<T>    take_latest / take_latest_per_key / wait / deadline status    reader.hpp
//   Qos          dds_qos_t owner and the per-topic presets                     qos.hpp
//   Sample<T>    owning sample; reserve()/resize()/elements() for sequences    sample.hpp
//   DdsError     what every init-phase failure throws                          error.hpp
//   decode_cdr   serialized bytes (as recorded) -> sample, without a reader    cdr.hpp
//
// No dependency on the physics core: server/app converts core state to these types.
#pragma once

#include "dds/cdr.hpp"
#include "dds/domain.hpp"
#include "dds/entity.hpp"
#include "dds/error.hpp"
#include "dds/qos.hpp"
#include "dds/reader.hpp"
#include "dds/sample.hpp"
#include "dds/status.hpp"
#include "dds/topic.hpp"
#include "dds/topic_traits.hpp"
#include "dds/writer.hpp"
