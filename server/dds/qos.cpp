#include "dds/qos.hpp"

#include "dds/error.hpp"

#include <new>
#include <utility>

namespace kudaku::dds {
namespace {

dds_qos_t* create_or_throw() {
  dds_qos_t* q = dds_create_qos();
  if (q == nullptr) throw std::bad_alloc();
  return q;
}

}  // namespace

Qos::Qos() : qos_(create_or_throw()) {}

Qos::~Qos() {
  if (qos_ != nullptr) dds_delete_qos(qos_);
}

Qos::Qos(const Qos& other) : qos_(create_or_throw()) {
  check(dds_copy_qos(qos_, other.qos_), "dds_copy_qos");
}

Qos& Qos::operator=(const Qos& other) {
  if (this != &other) {
    Qos copy(other);
    std::swap(qos_, copy.qos_);
  }
  return *this;
}

Qos::Qos(Qos&& other) noexcept : qos_(std::exchange(other.qos_, nullptr)) {}

Qos& Qos::operator=(Qos&& other) noexcept {
  std::swap(qos_, other.qos_);
  return *this;
}

Qos Qos::of(dds_entity_t entity) {
  Qos q;
  check(dds_get_qos(entity, q.qos_), "dds_get_qos");
  return q;
}

Qos& Qos::reliable(dds_duration_t max_blocking_time) {
  dds_qset_reliability(qos_, DDS_RELIABILITY_RELIABLE, max_blocking_time);
  return *this;
}

Qos& Qos::best_effort() {
  // The blocking time is meaningless for best-effort; 0 documents that nothing waits.
  dds_qset_reliability(qos_, DDS_RELIABILITY_BEST_EFFORT, 0);
  return *this;
}

Qos& Qos::keep_last(int32_t depth) {
  dds_qset_history(qos_, DDS_HISTORY_KEEP_LAST, depth);
  return *this;
}

Qos& Qos::keep_all() {
  dds_qset_history(qos_, DDS_HISTORY_KEEP_ALL, DDS_LENGTH_UNLIMITED);
  return *this;
}

Qos& Qos::volatile_durability() {
  dds_qset_durability(qos_, DDS_DURABILITY_VOLATILE);
  return *this;
}

Qos& Qos::transient_local() {
  dds_qset_durability(qos_, DDS_DURABILITY_TRANSIENT_LOCAL);
  return *this;
}

Qos& Qos::deadline(dds_duration_t period) {
  dds_qset_deadline(qos_, period);
  return *this;
}

Qos& Qos::resource_limits(int32_t max_samples, int32_t max_instances,
                          int32_t max_samples_per_instance) {
  dds_qset_resource_limits(qos_, max_samples, max_instances, max_samples_per_instance);
  return *this;
}

Qos preset_qos(QosPreset preset) {
  Qos q;
  switch (preset) {
    case QosPreset::kStream:
      q.best_effort().keep_last(1).volatile_durability().deadline(DDS_INFINITY);
      break;
    case QosPreset::kCommand:
      q.best_effort().keep_last(1).volatile_durability().deadline(kCommandDeadline);
      break;
    case QosPreset::kFeedback:
      q.best_effort().keep_last(1).volatile_durability().deadline(kFeedbackDeadline);
      break;
    case QosPreset::kTopology:
      q.reliable().keep_last(1).transient_local().deadline(DDS_INFINITY);
      break;
    case QosPreset::kControl:
      q.reliable().keep_last(kControlDepth).volatile_durability().deadline(DDS_INFINITY);
      break;
    case QosPreset::kSnapshot:
      q.reliable(kSnapshotMaxBlocking).keep_last(1).volatile_durability().deadline(DDS_INFINITY);
      break;
    case QosPreset::kSurface:
      q.reliable().keep_last(kSurfaceDepth).transient_local().deadline(DDS_INFINITY);
      // What a transient-local writer keeps for late joiners is its durability service's
      // history (Cyclone: keep-last 1 by default), not its own: the same depth.
      dds_qset_durability_service(q.get(), 0, DDS_HISTORY_KEEP_LAST, kSurfaceDepth,
                                  DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED,
                                  DDS_LENGTH_UNLIMITED);
      break;
    case QosPreset::kInput:
      q.reliable(kInputMaxBlocking).keep_last(kInputDepth).volatile_durability().deadline(
          DDS_INFINITY);
      break;
  }
  return q;
}

std::string_view preset_name(QosPreset preset) {
  switch (preset) {
    case QosPreset::kStream: return "stream";
    case QosPreset::kCommand: return "command";
    case QosPreset::kFeedback: return "feedback";
    case QosPreset::kTopology: return "topology";
    case QosPreset::kControl: return "control";
    case QosPreset::kSnapshot: return "snapshot";
    case QosPreset::kInput: return "input";
    case QosPreset::kSurface: return "surface";
  }
  return "unknown";
}

}  // namespace kudaku::dds
