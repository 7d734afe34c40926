#include "dds/status.hpp"

#include "dds/entity.hpp"
#include "dds/error.hpp"

#include <algorithm>

namespace kudaku::dds {
namespace {

// Absolute deadline of a relative timeout, saturating instead of overflowing on DDS_INFINITY.
dds_time_t deadline_after(dds_duration_t timeout) {
  const dds_time_t now = dds_time();
  return timeout >= DDS_INFINITY - now ? DDS_NEVER : now + timeout;
}

}  // namespace

uint32_t matched_count(dds_entity_t endpoint, EndpointKind kind) {
  if (kind == EndpointKind::kWriter) {
    dds_publication_matched_status_t st;
    check(dds_get_publication_matched_status(endpoint, &st), "dds_get_publication_matched_status");
    return st.current_count;
  }
  dds_subscription_matched_status_t st;
  check(dds_get_subscription_matched_status(endpoint, &st), "dds_get_subscription_matched_status");
  return st.current_count;
}

bool wait_for_status(dds_entity_t entity, uint32_t status_mask, dds_duration_t timeout) {
  // A waitset triggers on the entity's enabled statuses only; enable exactly the ones asked for
  // (so that, e.g., DATA_AVAILABLE cannot wake us) and put the caller's mask back afterwards.
  uint32_t saved_mask = 0;
  check(dds_get_status_mask(entity, &saved_mask), "dds_get_status_mask");
  check(dds_set_status_mask(entity, status_mask), "dds_set_status_mask");
  struct RestoreMask {
    dds_entity_t entity;
    uint32_t mask;
    ~RestoreMask() { (void)dds_set_status_mask(entity, mask); }
  } restore{entity, saved_mask};

  const dds_entity_t participant = check_entity(dds_get_participant(entity), "dds_get_participant");
  Entity waitset(check_entity(dds_create_waitset(participant), "dds_create_waitset"));
  check(dds_waitset_attach(waitset.get(), entity, 0), "dds_waitset_attach");
  const dds_return_t n = check(dds_waitset_wait(waitset.get(), nullptr, 0, timeout),
                               "dds_waitset_wait");
  // Detach before the waitset dies so the entity is left as found; a failure here changes
  // nothing, the waitset is deleted next.
  (void)dds_waitset_detach(waitset.get(), entity);
  return n > 0;
}

bool wait_for_matched(dds_entity_t endpoint, EndpointKind kind, uint32_t count,
                      dds_duration_t timeout) {
  const uint32_t mask = kind == EndpointKind::kWriter ? DDS_PUBLICATION_MATCHED_STATUS
                                                      : DDS_SUBSCRIPTION_MATCHED_STATUS;
  const dds_time_t deadline = deadline_after(timeout);
  // Reading the count clears the flag, so a match that lands between the read and the wait
  // raises it again and the wait returns at once: no lost wake-up.
  for (;;) {
    if (matched_count(endpoint, kind) >= count) return true;
    const dds_time_t now = dds_time();
    if (now >= deadline) return false;
    const dds_duration_t left = deadline == DDS_NEVER ? DDS_INFINITY : deadline - now;
    (void)wait_for_status(endpoint, mask, std::max<dds_duration_t>(left, 0));
  }
}

}  // namespace kudaku::dds
