#include "app/world_snapshot.hpp"

#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "common/state_hash.hpp"
#include "dds/cdr.hpp"

namespace kudaku::server {

namespace {

// How each element type of the state list travels: its STATE_VALUE_* kind, and for the double
// kinds how many doubles an element is and in which order (quaternions w x y z, as everywhere in
// the protocol). A type not listed here does not compile: add it with its kind to the IDL.
template <class T>
struct ValueCodec;

template <>
struct ValueCodec<std::uint64_t> {
  static constexpr std::uint8_t kind = kudaku_STATE_VALUE_U64;
};
template <>
struct ValueCodec<std::uint8_t> {
  static constexpr std::uint8_t kind = kudaku_STATE_VALUE_U8;
};
template <>
struct ValueCodec<double> {
  static constexpr std::uint8_t kind = kudaku_STATE_VALUE_F64;
  static constexpr std::size_t doubles = 1;
  static void put(const double& v, double* out) { out[0] = v; }
  static double get(const double* in) { return in[0]; }
};
template <>
struct ValueCodec<core::Vec3> {
  static constexpr std::uint8_t kind = kudaku_STATE_VALUE_VEC3;
  static constexpr std::size_t doubles = 3;
  static void put(const core::Vec3& v, double* out) {
    out[0] = v.x();
    out[1] = v.y();
    out[2] = v.z();
  }
  static core::Vec3 get(const double* in) { return {in[0], in[1], in[2]}; }
};
template <>
struct ValueCodec<core::Quat> {
  static constexpr std::uint8_t kind = kudaku_STATE_VALUE_QUAT;
  static constexpr std::size_t doubles = 4;
  static void put(const core::Quat& q, double* out) {
    out[0] = q.w();
    out[1] = q.x();
    out[2] = q.y();
    out[3] = q.z();
  }
  static core::Quat get(const double* in) { return {in[0], in[1], in[2], in[3]}; }
};

// The elements of a field's value: a vector's, or a scalar as one element.
template <class V>
auto element_span(V& v) {
  if constexpr (requires { v.data(); v.size(); })
    return std::span(v.data(), v.size());
  else
    return std::span(&v, 1);
}

template <class V>
using ElementOf = std::remove_cvref_t<decltype(element_span(std::declval<V&>())[0])>;

std::uint8_t extent_code(core::StateExtent e) {
  switch (e) {
    case core::StateExtent::kOne: return kudaku_STATE_EXTENT_ONE;
    case core::StateExtent::kMasses: return kudaku_STATE_EXTENT_MASSES;
    case core::StateExtent::kSprings: return kudaku_STATE_EXTENT_SPRINGS;
    case core::StateExtent::kTools: return kudaku_STATE_EXTENT_TOOLS;
    case core::StateExtent::kAnchors: return kudaku_STATE_EXTENT_ANCHORS;
  }
  return 255;
}

const char* extent_name(std::uint8_t e) {
  switch (e) {
    case kudaku_STATE_EXTENT_ONE: return "one value";
    case kudaku_STATE_EXTENT_MASSES: return "per mass";
    case kudaku_STATE_EXTENT_SPRINGS: return "per spring";
    case kudaku_STATE_EXTENT_TOOLS: return "per tool";
    case kudaku_STATE_EXTENT_ANCHORS: return "per friction anchor";
  }
  return "unknown";
}

const char* kind_name(std::uint8_t k) {
  switch (k) {
    case kudaku_STATE_VALUE_U64: return "uint64";
    case kudaku_STATE_VALUE_F64: return "double";
    case kudaku_STATE_VALUE_U8: return "flag (octet)";
    case kudaku_STATE_VALUE_VEC3: return "vector (3 doubles)";
    case kudaku_STATE_VALUE_QUAT: return "quaternion (4 doubles)";
  }
  return "unknown";
}

char* dup(const std::string& s) { return dds_string_dup(s.c_str()); }
std::string text(const char* s) { return s != nullptr ? s : ""; }

std::string num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

}  // namespace

void encode_snapshot(const core::State& state, std::uint32_t generation, std::uint8_t reason,
                     const SnapshotScene& scene, dds::Sample<kudaku_WorldSnapshot>& out) {
  dds::free_contents(out.get());
  kudaku_WorldSnapshot& s = out.get();
  s.generation = generation;
  s.tick = state.tick;
  s.state_hash = state_hash(state);
  s.reason = reason;
  s.protocol_version = kudaku_PROTOCOL_VERSION;
  s.server_version = dup(scene.server_version);
  s.scene_path = dup(scene.path);
  s.scene_yaml = dup(scene.yaml);
  dds::resize(s.overrides, static_cast<std::uint32_t>(scene.overrides.size()));
  for (std::size_t i = 0; i < scene.overrides.size(); ++i)
    s.overrides._buffer[i] = dup(scene.overrides[i]);
  s.dt = scene.dt;
  dds::resize(s.fields, static_cast<std::uint32_t>(core::state_field_count()));
  std::uint32_t index = 0;
  core::for_each_state_field(state, [&](const core::StateField& f, const auto& value) {
    kudaku_StateFieldValues& fv = s.fields._buffer[index++];
    std::snprintf(fv.name, sizeof fv.name, "%.*s", static_cast<int>(f.name.size()), f.name.data());
    fv.extent = extent_code(f.extent);
    const auto elements = element_span(value);
    using E = ElementOf<decltype(value)>;
    fv.kind = ValueCodec<E>::kind;
    fv.count = static_cast<std::uint32_t>(elements.size());
    if constexpr (std::is_same_v<E, std::uint64_t>) {
      dds::resize(fv.u64, fv.count);
      std::memcpy(fv.u64._buffer, elements.data(), elements.size_bytes());
    } else if constexpr (std::is_same_v<E, std::uint8_t>) {
      dds::resize(fv.u8, fv.count);
      std::memcpy(fv.u8._buffer, elements.data(), elements.size_bytes());
    } else {
      dds::resize(fv.f64, static_cast<std::uint32_t>(elements.size() * ValueCodec<E>::doubles));
      for (std::size_t i = 0; i < elements.size(); ++i)
        ValueCodec<E>::put(elements[i], fv.f64._buffer + i * ValueCodec<E>::doubles);
    }
  });
}

WorldSnapshotData decode_snapshot(const kudaku_WorldSnapshot& in) {
  WorldSnapshotData d;
  d.generation = in.generation;
  d.tick = in.tick;
  d.state_hash = in.state_hash;
  d.reason = in.reason;
  const std::string where = "WorldSnapshot of tick " + std::to_string(in.tick) + " (generation " +
                            std::to_string(in.generation) + ")";
  auto fail = [&](const std::string& why) { throw SnapshotError(where + ": " + why); };
  d.scene.path = text(in.scene_path);
  d.scene.yaml = text(in.scene_yaml);
  d.scene.server_version = text(in.server_version);
  for (std::uint32_t i = 0; i < in.overrides._length; ++i)
    d.scene.overrides.push_back(text(in.overrides._buffer[i]));
  d.scene.dt = in.dt;
  d.scene.protocol_version = in.protocol_version;
  if (!(std::isfinite(in.dt) && in.dt > 0))
    fail("dt = " + num(in.dt) + ": a time step must be a positive finite number of seconds");
  if (d.scene.yaml.empty()) fail("scene_yaml is empty: the snapshot does not say its scene");
  if (in.fields._length != core::state_field_count())
    fail("it has " + std::to_string(in.fields._length) + " state fields, this build's state list has " +
         std::to_string(core::state_field_count()) + " (docs/model.md, \"State\")");

  std::uint64_t extent_count[5] = {1, 0, 0, 0, 0};
  bool extent_seen[5] = {true, false, false, false, false};
  std::uint32_t index = 0;
  core::for_each_state_field(d.state, [&](const core::StateField& f, auto& value) {
    const kudaku_StateFieldValues& fv = in.fields._buffer[index];
    const std::string name(fv.name, strnlen(fv.name, sizeof fv.name));
    const std::string field = "field " + std::to_string(index) + " (" + std::string(f.name) + ")";
    ++index;
    if (name != f.name)
      fail(field + ": it is named '" + name + "'; this build's state list has '" +
           std::string(f.name) + "' there");
    const std::uint8_t extent = extent_code(f.extent);
    if (fv.extent != extent)
      fail(field + ": extent " + std::to_string(fv.extent) + " (" + extent_name(fv.extent) +
           "), the state list says " + std::to_string(extent) + " (" + extent_name(extent) + ")");
    using E = ElementOf<decltype(value)>;
    if (fv.kind != ValueCodec<E>::kind)
      fail(field + ": kind " + std::to_string(fv.kind) + " (" + kind_name(fv.kind) +
           "), the state list holds " + kind_name(ValueCodec<E>::kind));
    // The count, against its sequence and against the other fields of the same extent.
    const std::uint64_t count = fv.count;
    if (!extent_seen[extent]) {
      extent_seen[extent] = true;
      extent_count[extent] = count;
    } else if (count != extent_count[extent]) {
      fail(field + ": count " + std::to_string(count) + ", but the fields before it have " +
           std::to_string(extent_count[extent]) + " elements " + extent_name(extent));
    }
    auto check_empty = [&](std::uint32_t length, const char* seq) {
      if (length != 0)
        fail(field + ": its " + seq + " sequence has " + std::to_string(length) +
             " values; a " + kind_name(fv.kind) + " field has none there");
    };
    auto check_length = [&](std::uint64_t length, std::uint64_t want, const char* seq) {
      if (length != want)
        fail(field + ": count " + std::to_string(count) + " needs " + std::to_string(want) +
             " values in " + seq + ", it has " + std::to_string(length));
    };
    if (f.extent == core::StateExtent::kOne && count != 1)
      fail(field + ": count " + std::to_string(count) + ", a single value has 1");
    // The count against the sequence it needs before anything is sized by it: a hostile count
    // never allocates more than the message's own values.
    if constexpr (std::is_same_v<E, std::uint64_t>) {
      check_length(fv.u64._length, count, "u64");
      check_empty(fv.f64._length, "f64");
      check_empty(fv.u8._length, "u8");
    } else if constexpr (std::is_same_v<E, std::uint8_t>) {
      check_length(fv.u8._length, count, "u8");
      check_empty(fv.f64._length, "f64");
      check_empty(fv.u64._length, "u64");
    } else {
      check_length(fv.f64._length, count * ValueCodec<E>::doubles, "f64");
      check_empty(fv.u64._length, "u64");
      check_empty(fv.u8._length, "u8");
    }
    if constexpr (requires { value.resize(0); }) {
      value.resize(static_cast<std::size_t>(count));
    }
    const auto elements = element_span(value);
    if constexpr (std::is_same_v<E, std::uint64_t>) {
      std::memcpy(elements.data(), fv.u64._buffer, elements.size_bytes());
    } else if constexpr (std::is_same_v<E, std::uint8_t>) {
      for (std::uint64_t i = 0; i < count; ++i) {
        const std::uint8_t v = fv.u8._buffer[i];
        if (v > 1)
          fail(field + ", element " + std::to_string(i) + ": value " + std::to_string(v) +
               ", a flag is 0 or 1");
        elements[i] = v;
      }
    } else {
      constexpr std::size_t per = ValueCodec<E>::doubles;
      for (std::uint64_t i = 0; i < count; ++i) {
        const double* v = fv.f64._buffer + i * per;
        for (std::size_t c = 0; c < per; ++c)
          if (!std::isfinite(v[c]))
            fail(field + ", element " + std::to_string(i) + ": value " + num(v[c]) +
                 " is not finite");
        elements[i] = ValueCodec<E>::get(v);
      }
    }
  });
  if (d.state.tick != in.tick)
    fail("its tick field says " + std::to_string(d.state.tick) + ", the snapshot " +
         std::to_string(in.tick));
  const std::uint64_t h = state_hash(d.state);
  if (h != in.state_hash)
    fail("the values hash to " + hash_hex(h) + ", the snapshot says " + hash_hex(in.state_hash) +
         ": it is damaged (a value was changed after the server wrote it)");
  return d;
}

WorldSnapshotData decode_snapshot_cdr(std::span<const std::uint8_t> cdr) {
  dds::Sample<kudaku_WorldSnapshot> s;
  std::string error;
  if (!dds::decode(cdr, s, error)) throw SnapshotError("not a readable WorldSnapshot: " + error);
  return decode_snapshot(*s);
}

std::uint64_t snapshot_state_bytes(std::uint64_t masses, std::uint64_t springs, std::uint64_t tools,
                                   std::uint64_t anchors) {
  std::uint64_t bytes = 0;
  core::State probe;
  core::for_each_state_field(probe, [&](const core::StateField& f, const auto& value) {
    using E = ElementOf<decltype(value)>;
    const std::uint64_t n = f.extent == core::StateExtent::kMasses    ? masses
                            : f.extent == core::StateExtent::kSprings ? springs
                            : f.extent == core::StateExtent::kTools   ? tools
                            : f.extent == core::StateExtent::kAnchors ? anchors
                                                                      : 1;
    std::uint64_t per = sizeof(E);
    if constexpr (requires { ValueCodec<E>::doubles; }) per = ValueCodec<E>::doubles * sizeof(double);
    bytes += n * per;
  });
  return bytes;
}

}  // namespace kudaku::server
