#include "kudaku_client/ownership.hpp"

#include <algorithm>
#include <cstring>

namespace kudaku::client {

Guid guid_of(dds_entity_t entity) {
  dds_guid_t g{};
  dds::check(dds_get_guid(entity, &g), "dds_get_guid");
  Guid out{};
  std::memcpy(out.data(), g.v, out.size());
  return out;
}

bool owns(const kudaku_ToolFeedback& fb, const Guid& writer_guid) noexcept {
  static_assert(sizeof fb.owner == std::tuple_size_v<Guid>);
  const bool any = std::any_of(std::begin(fb.owner), std::end(fb.owner), [](std::uint8_t b) { return b != 0; });
  return any && std::memcmp(fb.owner, writer_guid.data(), writer_guid.size()) == 0;
}

std::array<double, 3> force_to_render(const kudaku_ToolFeedback& fb, const Guid& writer_guid) noexcept {
  if (!owns(fb, writer_guid)) return {0, 0, 0};
  return {fb.force[0], fb.force[1], fb.force[2]};
}

}  // namespace kudaku::client
