// The mutable state of a World, and the one list of its fields.
//
// Every value that changes during a run and influences the next step is a field of State, and
// every field is listed exactly once in KUDAKU_STATE_FIELDS. World::set_state (size checks),
// state equality, the state hash (server/common/state_hash.cpp) and the tests are loops over that
// list, so a new field is hashed, compared and restored by adding one line (the static_assert
// below refuses a field that is declared but not listed). docs/model.md, "State", documents the
// list. What is not listed is derived from the listed fields (the drives' hold from the tick, the
// springs per mass and the fragments from spring_connected) or is a cache that never changes a
// result (the contact list).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string_view>
#include <type_traits>
#include <vector>

#include "core/types.hpp"

namespace kudaku::core {

/// What the length of a field follows.
enum class StateExtent : std::uint8_t {
  kOne,      ///< a single value
  kMasses,   ///< one entry per mass (Model::mass_count())
  kSprings,  ///< one entry per spring (Model::spring_count())
  kTools,    ///< one entry per tool (Model::tools.size())
  kAnchors,  ///< one entry per friction anchor (Model::friction_anchor_count(): tools x bodies
             ///< when a tool contact has friction, else none)
};

struct State {
  std::uint64_t tick = 0;
  std::vector<Vec3> position_m;
  std::vector<Vec3> velocity_m_per_s;
  std::vector<double> spring_yield_ratio;
  std::vector<double> spring_plastic_m;
  std::vector<std::uint8_t> spring_connected;
  std::vector<std::uint8_t> spring_loading;
  std::vector<Vec3> solver_warm_start;
  std::vector<Vec3> tool_target_position_m;
  std::vector<Vec3> tool_previous_position_m;
  std::vector<Quat> tool_target_orientation;
  std::vector<Quat> tool_previous_orientation;
  std::vector<std::uint64_t> friction_face;
  std::vector<Vec3> friction_body_point;
  std::vector<Vec3> friction_tool_point;
  std::vector<double> friction_static_share;
};

// X(name, extent, description): the fields of State in hash and serialisation order.
#define KUDAKU_STATE_FIELDS(X)                                                                   \
  X(tick, kOne, "ticks stepped since the scene was built")                                      \
  X(position_m, kMasses, "mass positions [m]")                                                   \
  X(velocity_m_per_s, kMasses, "mass velocities [m/s]")                                          \
  X(spring_yield_ratio, kSprings, "current yield ratio y_p (rises as a spring hardens)")          \
  X(spring_plastic_m, kSprings, "plastic length l_c [m]")                                        \
  X(spring_connected, kSprings, "eta: 1 while connected, 0 once broken")                          \
  X(spring_loading, kSprings,                                                                    \
    "implicit: 1 when the spring hardened in the last step (its tangent is k2 while lengthening)") \
  X(solver_warm_start, kMasses, "implicit: the last step's velocity change, CG's first guess [m/s]") \
  X(tool_target_position_m, kTools, "per tool: commanded position for the coming step [m]")       \
  X(tool_previous_position_m, kTools, "per tool: commanded position of the step before [m]")      \
  X(tool_target_orientation, kTools, "per tool: commanded orientation for the coming step")       \
  X(tool_previous_orientation, kTools, "per tool: commanded orientation of the step before")     \
  X(friction_face, kAnchors,                                                                     \
    "per tool and body: the surface face the stick anchor is on, or kNoAnchor (released)")       \
  X(friction_body_point, kAnchors, "per tool and body: the anchor's barycentric weights on that face") \
  X(friction_tool_point, kAnchors, "per tool and body: the anchor's point on the tool, from its handle masses' centroid [m]") \
  X(friction_static_share, kAnchors,                                                             \
    "per tool and body: w in [0, 1], the friction limit's share of (mu_s - mu_d) above mu_d")

/// State::friction_face of a released anchor (no stick point: the tool does not touch the body).
inline constexpr std::uint64_t kNoAnchor = ~std::uint64_t{0};

/// Name, extent and description of one field of State.
struct StateField {
  std::string_view name;
  StateExtent extent;
  std::string_view description;
};

// The list expands to a sum of unary-plus terms, each the size of the member itself (a
// std::vector's too): the sum equals sizeof(State) only when every member is listed.
// NOLINTNEXTLINE(bugprone-macro-parentheses)
#define KUDAKU_STATE_SIZEOF(name, extent, description) +sizeof(State::name)
// NOLINTNEXTLINE(bugprone-sizeof-container)
static_assert(sizeof(State) == 0 KUDAKU_STATE_FIELDS(KUDAKU_STATE_SIZEOF),
              "every field of State must be listed in KUDAKU_STATE_FIELDS");
#undef KUDAKU_STATE_SIZEOF

/// f(field, value) for every field of `s`, in list order; `value` is `s`'s member (const when `s`
/// is), either a scalar or a std::vector.
template <class S, class F>
  requires std::is_same_v<std::remove_const_t<S>, State>
void for_each_state_field(S& s, F&& f) {
#define KUDAKU_STATE_VISIT(name, extent, description) \
  f(StateField{#name, StateExtent::extent, description}, s.name);
  KUDAKU_STATE_FIELDS(KUDAKU_STATE_VISIT)
#undef KUDAKU_STATE_VISIT
}

/// f(field, a_value, b_value) for every field, in list order (each const when its state is).
template <class SA, class SB, class F>
  requires std::is_same_v<std::remove_const_t<SA>, State> && std::is_same_v<std::remove_const_t<SB>, State>
void for_each_state_field(SA& a, SB& b, F&& f) {
#define KUDAKU_STATE_VISIT2(name, extent, description) \
  f(StateField{#name, StateExtent::extent, description}, a.name, b.name);
  KUDAKU_STATE_FIELDS(KUDAKU_STATE_VISIT2)
#undef KUDAKU_STATE_VISIT2
}

/// Element types a field may hold: plain numbers, or Eigen's fixed vectors of doubles with no
/// padding (so a field's bytes are its values and nothing else).
template <class T>
inline constexpr bool kPlainStateValue = std::is_arithmetic_v<T> ||
                                         (std::is_same_v<T, Vec3> && sizeof(Vec3) == 3 * sizeof(double)) ||
                                         (std::is_same_v<T, Quat> && sizeof(Quat) == 4 * sizeof(double));

/// The bytes of one field's value (a scalar, or a vector's elements), for hashing and saving.
template <class T>
std::span<const std::byte> state_field_bytes(const T& v) {
  if constexpr (requires { v.data(); v.size(); }) {
    static_assert(kPlainStateValue<typename T::value_type>);
    return {reinterpret_cast<const std::byte*>(v.data()), v.size() * sizeof(typename T::value_type)};
  } else {
    static_assert(kPlainStateValue<T>);
    return {reinterpret_cast<const std::byte*>(&v), sizeof(T)};
  }
}

/// The same, writable (for restoring a field from saved bytes of the right size).
template <class T>
std::span<std::byte> state_field_bytes_mut(T& v) {
  const auto b = state_field_bytes(static_cast<const T&>(v));
  return {const_cast<std::byte*>(b.data()), b.size()};
}

/// Copies every field of `from` into `to` without allocating (the 1 kHz tick's hand-off of the
/// whole state): each of `to`'s vectors must already have the size of `from`'s. Returns false,
/// having copied nothing, when one has not.
inline bool copy_state_into(const State& from, State& to) noexcept {
  bool sizes_match = true;
  for_each_state_field(from, to, [&](const StateField&, const auto& a, const auto& b) {
    if constexpr (requires { a.size(); }) sizes_match = sizes_match && a.size() == b.size();
  });
  if (!sizes_match) return false;
  for_each_state_field(from, to, [](const StateField&, const auto& a, auto& b) {
    const auto src = state_field_bytes(a);
    const auto dst = state_field_bytes_mut(b);
    if (!src.empty()) std::memcpy(dst.data(), src.data(), src.size());
  });
  return true;
}

/// Number of fields in the list.
constexpr std::size_t state_field_count() {
// NOLINTNEXTLINE(bugprone-macro-parentheses): a sum of unary-plus terms
#define KUDAKU_STATE_COUNT(name, extent, description) +1
  return 0 KUDAKU_STATE_FIELDS(KUDAKU_STATE_COUNT);
#undef KUDAKU_STATE_COUNT
}

/// The first field (in list order) whose values differ bit for bit (sizes included), or an empty
/// name when the states are identical.
std::string_view first_difference(const State& a, const State& b);

/// Bit-for-bit equality of every listed field (so NaN equals the same NaN, and 0.0 differs
/// from -0.0): the equality of the state hash.
inline bool operator==(const State& a, const State& b) { return first_difference(a, b).empty(); }

}  // namespace kudaku::core
