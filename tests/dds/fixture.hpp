// Shared test fixtures for tests/dds: a private loopback domain per test, and waiting helpers.
#pragma once

#include "dds/kudaku_dds.hpp"

#include <cstdint>
#include <functional>

namespace kudaku::dds::test {

/// Every test gets its own domain id, so tests run in parallel (ctest -j) never hear each
/// other: a domain id selects the UDP ports, and discovery never crosses ids. The enumerators
/// count up from kFirst, so no two tests can share an id; ids stay within 0..231, where the
/// ports of config/cyclonedds.xml exist. Other test areas should use ids below 100.
enum class TestDomain : dds_domainid_t {
  kFirst = 100,
  kRoundTripToolCommand = kFirst,
  kRoundTripToolFeedback,
  kRoundTripBodyTopology,
  kRoundTripBodyState,
  kRoundTripSimStatus,
  kRoundTripSimProfile,
  kRoundTripSimControlRequest,
  kRoundTripSimControlReply,
  kRoundTripEmptySequences,
  kLateJoinerTopology,
  kLateJoinerDispose,
  kTakeLatestPerKey,
  kTakeLatestPerKeyPreset,
  kTakeLatestKeyless,
  kTakeLatestEmpty,
  kCapacityOverflow,
  kWaitTimeout,
  kRequestedDeadline,
  kOfferedDeadline,
  kQosPresets,
  kQosIncompatibleDeadline,
  kConfigFile,
  kConfigString,
  kInvalidConfig,
  kMissingConfigFile,
  kDuplicateDomain,
  kEnvironmentConfig,
  kHotPathFixed,
  kHotPathSequences,
  kHotPathWrite,
  kCrossProcess,
  kFirstBlockEnd,  // ids 100..130 (docs/protocol.md); tests/safety starts at 131
  // The pooled sertype's tests: 174..178 (100..130 are full; 170..173 are tests/recording's and
  // tests/bridge's).
  kPooledBytesFeedback = 174,
  kPooledBytesStatus,
  kPooledInstances,
  kPooledRefusal,
  kPooledHeap,
  kEnd
};
static_assert(static_cast<dds_domainid_t>(TestDomain::kFirstBlockEnd) <= 131, "ids 100..130, below tests/safety's 131..169");
static_assert(static_cast<dds_domainid_t>(TestDomain::kEnd) <= 179, "ids 174..178, below tests/recording's 180..182");

inline dds_domainid_t id(TestDomain d) { return static_cast<dds_domainid_t>(d); }

/// Discovery and delivery waits. Generous: a loaded 2-core VM can stall a process for seconds,
/// and a wait that succeeds returns as soon as its condition holds.
inline constexpr dds_duration_t kWaitTimeout = DDS_SECS(10);

/// A loopback domain (loopback_config()) with one participant in it.
struct LoopbackDomain {
  explicit LoopbackDomain(TestDomain d) : domain(id(d), loopback_config()), participant(domain) {}

  Domain domain;
  Participant participant;
};

/// Repeats `step` until it returns true or `timeout` passes, waiting on `reader` between tries
/// (a waitset wait, woken by data, not a sleep). Returns whether `step` succeeded.
template <TopicType T>
bool take_until(Reader<T>& reader, const std::function<bool()>& step, dds_duration_t timeout) {
  const dds_time_t deadline = dds_time() + timeout;
  for (;;) {
    if (step()) return true;
    const dds_time_t now = dds_time();
    if (now >= deadline) return false;
    if (reader.wait(deadline - now) < 0) return false;
  }
}

}  // namespace kudaku::dds::test
