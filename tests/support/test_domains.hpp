// DDS domain ids 131..169: one per test of tests/safety and the tests added with it (security,
// faults, soak, bad input, replay's guard). Each test has its own id so ctest -j never lets two
// tests hear each other; the enumerators count up, so no two share one. The other areas keep
// their ranges (docs/protocol.md, "Domain and configuration").
#pragma once

#include <dds/dds.h>

namespace kudaku::test {

enum class Domain : dds_domainid_t {
  kFirst = 131,
  // tests/safety/test_ownership.cpp
  kSecondWriter = kFirst,
  kUnknownFlood,
  kExtremeSeq,
  kWriterLeaves,
  kTwoDevicesRace,
  // tests/safety/test_transitions.cpp
  kFirstPoseFar,
  kPauseLiftResume,
  kReconnectFar,
  kJumpFreeSpace,
  kJumpIntoContact,
  kResetWhilePressing,
  kLoadWhilePressing,
  kClaimInContact,
  kJumpIntoContactFalcon,
  kResetWhilePressingFalcon,
  kLoadWhilePressingFalcon,
  kClaimInContactFalcon,
  kTurnJump,
  // tests/safety/test_control_plane.cpp
  kHostileNames,
  kHostileFiles,
  kBudget,
  kStepCost,
  kLargeLoad,
  kClientTable,
  // tests/safety/test_bad_input.cpp
  kBadToolCommand,
  kBadControlRequest,
  // tests/safety/test_process_faults.cpp
  kSigterm,
  kCommandLogFull,
  kKillToolPressing,
  kKillServerRestart,
  kStopViewer,
  kPartition,
  // tests/replay, tests/safety/test_security.cpp, the soak
  kReplayGuard,
  kSecureApplied,
  kSecureNoIdentity,
  kSecureViewerWrites,
  kSoak,
  // tests/safety/test_control_plane.cpp: mesh scenes
  kMeshScenes,
  kEnd
};
static_assert(static_cast<dds_domainid_t>(Domain::kEnd) <= 170, "ids 131..169 only");
static_assert(static_cast<dds_domainid_t>(Domain::kSoak) == 167,
              "tests/soak/CMakeLists.txt passes 167 to scripts/soak.sh");

inline dds_domainid_t id(Domain d) { return static_cast<dds_domainid_t>(d); }

// DDS domain ids 20..38: tests/safety/test_security.cpp's refusals and the secure demo's tool
// (131..169 are full).
enum class SecureDomain : dds_domainid_t {
  kFirst = 20,
  kDemoTool = kFirst,
  kDeviceResets,
  kRefusedServer,
  kRefusedTool,
  kRefusedView,
  kRefusedRecord,
  kRefusedReplay,
  kRefusedLatency,
  kRefusedBridge,
  kRefusedSnapshot,
  kRefusedDriverTemplate,
  kEnd
};
static_assert(static_cast<dds_domainid_t>(SecureDomain::kEnd) <= 39, "ids 20..38 only (39: scripts/latency_report.sh)");

inline dds_domainid_t id(SecureDomain d) { return static_cast<dds_domainid_t>(d); }

// DDS domain ids 55..56: the DDS intake fuzz targets of tests/fuzz (server_fuzz_rig.hpp), apart
// from every other test's, so a fuzz run beside ctest hears no test and no test hears it (between
// tests/verify's 50..54 and tests/integration's 60..99; tests/latency has 40..49).
enum class FuzzDomain : dds_domainid_t {
  kFirst = 55,
  kToolCommand = kFirst,
  kControlRequest,
  kEnd
};
static_assert(static_cast<dds_domainid_t>(FuzzDomain::kEnd) <= 57, "ids 55..56 only");
static_assert(static_cast<dds_domainid_t>(FuzzDomain::kFirst) > 54,
              "above the refusal tests' 20..38, scripts/latency_report.sh's 39, tests/latency's 40..49 "
              "and tests/verify's 50..54");
static_assert(static_cast<dds_domainid_t>(FuzzDomain::kEnd) <= 60, "below tests/integration's 60..99");

constexpr dds_domainid_t id(FuzzDomain d) { return static_cast<dds_domainid_t>(d); }

}  // namespace kudaku::test
