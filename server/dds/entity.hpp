// Ownership of one Cyclone entity handle.
#pragma once

#include <dds/dds.h>

#include <utility>

namespace kudaku::dds {

/// Owns a dds_entity_t and deletes it (with all its children) on destruction. Move-only.
///
/// Cyclone deletes children with their parent, so destroying, say, a Participant before its
/// Writers leaves the Writers with dead handles: their calls then return
/// DDS_RETCODE_BAD_PARAMETER / ALREADY_DELETED instead of crashing, and their own destructors
/// are harmless. Declaring the objects in creation order gives the right destruction order.
class Entity {
 public:
  Entity() noexcept = default;
  explicit Entity(dds_entity_t handle) noexcept : handle_(handle) {}
  ~Entity() { reset(); }

  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;
  Entity(Entity&& other) noexcept : handle_(std::exchange(other.handle_, 0)) {}
  Entity& operator=(Entity&& other) noexcept {
    if (this != &other) {
      reset();
      handle_ = std::exchange(other.handle_, 0);
    }
    return *this;
  }

  dds_entity_t get() const noexcept { return handle_; }
  explicit operator bool() const noexcept { return handle_ > 0; }

  /// Deletes the entity now. The result is ignored on purpose: the only failure is a handle
  /// that a parent's deletion already took, which is the state we want.
  void reset() noexcept {
    if (handle_ > 0) (void)dds_delete(handle_);
    handle_ = 0;
  }

 private:
  dds_entity_t handle_ = 0;
};

}  // namespace kudaku::dds
