// tests/clients: one loopback domain id per DDS test, in 200..219 (tests/dds uses 100 and up,
// other areas below 100), so ctest -j never lets two tests hear each other.
#pragma once

#include "dds/kudaku_dds.hpp"

namespace kudaku::client::test {

enum class TestDomain : dds_domainid_t {
  kFirst = 200,
  kPokeInProcess = kFirst,
  kStdinInProcess,
  kDisengage,
  kNoServer,
  kProgramJson,
  kProgramStdin,
  kProgramSigint,
  kEnd
};
static_assert(static_cast<dds_domainid_t>(TestDomain::kEnd) <= 220);

inline dds_domainid_t id(TestDomain d) { return static_cast<dds_domainid_t>(d); }

/// Discovery waits: generous (loaded 2-core VM); they return as soon as the condition holds.
inline constexpr dds_duration_t kWaitTimeout = DDS_SECS(20);

}  // namespace kudaku::client::test
