// QoS: a small owner of dds_qos_t and the named presets of kudaku's topics.
//
// Every topic has one preset, used by both its writers and its readers, so a kudaku writer and a
// kudaku reader always match (offered == requested). docs/protocol.md, "QoS", says why each is
// what it is; tests/dds/test_qos.cpp reads the presets back from live entities.
#pragma once

#include <dds/dds.h>

#include <cstdint>
#include <string_view>

namespace kudaku::dds {

/// The QoS families of kudaku's topics.
enum class QosPreset {
  /// BodyState, SimStatus, SimProfile: best-effort, keep-last-1, volatile. A late or lost sample
  /// is worth nothing once the next one exists; never block or queue behind old data.
  kStream,
  /// ToolCommand: kStream plus a deadline of kCommandDeadline. The server requests it (its
  /// readers count a tool silent for that long as missed); tool clients must offer it or better,
  /// or their writer does not match (deadline is request-versus-offer).
  kCommand,
  /// ToolFeedback: kStream plus a deadline of kFeedbackDeadline, offered by the server's writer
  /// and requested by readers, so a client can detect a stalled server without its own timer.
  kFeedback,
  /// BodyTopology: reliable, transient-local, keep-last-1 per instance (body): a viewer joining
  /// late receives the current topology of every body from the writer's history.
  kTopology,
  /// SimControlRequest / SimControlReply: reliable, volatile, keep-last-kControlDepth per
  /// instance (client): requests are not lost, and a flooding client cannot grow the server's
  /// memory without bound.
  kControl,
  /// WorldSnapshot: reliable, volatile, keep-last-1. A snapshot is large (docs/protocol.md,
  /// "WorldSnapshot") and rare; it must arrive whole, but only the newest one matters, so a
  /// writer never holds more than one and a reader not many (kSnapshotReaderDepth).
  kSnapshot,
  /// ToolInput: reliable, volatile, keep-last-kInputDepth per instance (tool), max blocking
  /// kInputMaxBlocking. Every tick's input is what a recording needs to be verified, so a
  /// recorder that falls behind for less than a second gets the missing ones retransmitted.
  /// Written by the server's publisher thread, never by the tick.
  kInput,
  /// BodySurface: reliable, transient-local, keep-last-kSurfaceDepth per instance (body): a
  /// change list must arrive and in order, and a viewer joining late receives the last full
  /// surface and the changes after it (the server writes a full one every
  /// kudaku_SURFACE_FULL_EVERY revisions, fewer than the depth). Written by the publisher thread.
  kSurface,
};

/// ToolCommand deadline period [ns]: 20 ms is 20 missed cycles of a 1 kHz device.
inline constexpr dds_duration_t kCommandDeadline = DDS_MSECS(20);
/// ToolFeedback deadline period [ns]: the server writes every 1 ms; 5 ms of silence is a stall.
inline constexpr dds_duration_t kFeedbackDeadline = DDS_MSECS(5);
/// Longest a reliable write may block when the writer's history is full [ns]. Reliable topics are
/// written outside the tick (topology at load, control replies), never by the 1 kHz loop.
inline constexpr dds_duration_t kReliableMaxBlocking = DDS_MSECS(100);
/// History depth per client of the control topics.
inline constexpr int32_t kControlDepth = 32;
/// History depth of a recorder's or replay's WorldSnapshot reader / writer: each sample can be
/// megabytes, so a stalled reader holds at most this many (a burst of requests beyond it keeps
/// the newest).
inline constexpr int32_t kSnapshotReaderDepth = 4;
/// BodySurface samples kept per body (kudaku_SURFACE_HISTORY_DEPTH of the IDL).
inline constexpr int32_t kSurfaceDepth = 16;
/// ToolInput samples a writer keeps per tool for retransmission: one second at 1 kHz.
inline constexpr int32_t kInputDepth = 1000;
/// Longest a ToolInput write waits for a slow reliable reader [ns] (the publisher thread).
inline constexpr dds_duration_t kInputMaxBlocking = DDS_MSECS(10);
/// Longest a WorldSnapshot write waits for a slow reliable reader [ns] (the server's snapshot
/// thread, never the tick).
inline constexpr dds_duration_t kSnapshotMaxBlocking = DDS_SECS(1);

/// Owns one dds_qos_t. Building one allocates: init phase only.
class Qos {
 public:
  /// Every policy unset: an entity created with it gets Cyclone's defaults (or its topic's).
  Qos();
  ~Qos();
  Qos(const Qos& other);
  Qos& operator=(const Qos& other);
  Qos(Qos&& other) noexcept;
  Qos& operator=(Qos&& other) noexcept;

  /// The QoS an entity is running with (dds_get_qos), for inspection and tests.
  static Qos of(dds_entity_t entity);

  // Setters return *this so presets read as one expression.
  Qos& reliable(dds_duration_t max_blocking_time = kReliableMaxBlocking);
  Qos& best_effort();
  Qos& keep_last(int32_t depth);
  Qos& keep_all();
  Qos& volatile_durability();
  Qos& transient_local();
  /// Offered (writer) or requested (reader) maximum period between samples of one instance.
  Qos& deadline(dds_duration_t period);
  /// Bounds of a reader's history: samples in all, instances, samples per instance. A sample
  /// beyond them is refused (sample-rejected status) instead of growing memory. Every reader of
  /// the server sets them (docs/safety.md, "Floods").
  Qos& resource_limits(int32_t max_samples, int32_t max_instances,
                       int32_t max_samples_per_instance);

  const dds_qos_t* get() const noexcept { return qos_; }
  dds_qos_t* get() noexcept { return qos_; }

 private:
  dds_qos_t* qos_;
};

/// The full QoS of a preset (reliability, history, durability, deadline all set explicitly, so
/// nothing depends on Cyclone's defaults).
Qos preset_qos(QosPreset preset);

std::string_view preset_name(QosPreset preset);

}  // namespace kudaku::dds
