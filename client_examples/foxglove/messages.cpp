#include "foxglove/messages.hpp"

#include "foxglove/cdr_stream.hpp"
#include "foxglove_idl_text.hpp"

namespace kudaku::foxglove {

std::string_view foxglove_idl_text() noexcept { return kFoxgloveIdlText; }

Time time_from_ns(std::int64_t unix_ns) noexcept {
  if (unix_ns <= 0) return {};
  const std::int64_t sec = unix_ns / 1'000'000'000;
  if (sec > 0xffffffffLL) return {0xffffffffu, 999'999'999u};
  return {static_cast<std::uint32_t>(sec), static_cast<std::uint32_t>(unix_ns % 1'000'000'000)};
}

std::int64_t time_to_ns(const Time& t) noexcept {
  return static_cast<std::int64_t>(t.sec) * 1'000'000'000 + t.nsec;
}

std::string_view metadata_value(const SceneEntity& e, std::string_view key) noexcept {
  for (const auto& kv : e.metadata)
    if (kv.key == key) return kv.value;
  return {};
}

// ---- encoding, member by member in the order of foxglove_scene.idl ---------------------------
namespace {

void put(CdrWriter& w, const Time& t) {
  w.u32(t.sec);
  w.u32(t.nsec);
}
void put(CdrWriter& w, const Vector3& v) {
  w.f64(v.x);
  w.f64(v.y);
  w.f64(v.z);
}
void put(CdrWriter& w, const Quaternion& q) {
  w.f64(q.x);
  w.f64(q.y);
  w.f64(q.z);
  w.f64(q.w);
}
void put(CdrWriter& w, const Pose& p) {
  put(w, p.position);
  put(w, p.orientation);
}
void put(CdrWriter& w, const Color& c) {
  w.f64(c.r);
  w.f64(c.g);
  w.f64(c.b);
  w.f64(c.a);
}
void put(CdrWriter& w, const ArrowPrimitive& a) {
  put(w, a.pose);
  w.f64(a.shaft_length);
  w.f64(a.shaft_diameter);
  w.f64(a.head_length);
  w.f64(a.head_diameter);
  put(w, a.color);
}
void put(CdrWriter& w, const SpherePrimitive& s) {
  put(w, s.pose);
  put(w, s.size);
  put(w, s.color);
}
void put(CdrWriter& w, const LinePrimitive& l) {
  w.u32(static_cast<std::uint32_t>(l.type));
  put(w, l.pose);
  w.f64(l.thickness);
  w.boolean(l.scale_invariant);
  w.count(l.points.size());
  for (const auto& p : l.points) put(w, p);
  put(w, l.color);
  w.count(l.colors.size());
  for (const auto& c : l.colors) put(w, c);
  w.count(l.indices.size());
  w.u32_array(l.indices.data(), l.indices.size());
}
void put(CdrWriter& w, const TriangleListPrimitive& t) {
  put(w, t.pose);
  w.count(t.points.size());
  for (const auto& p : t.points) put(w, p);
  put(w, t.color);
  w.count(t.colors.size());
  for (const auto& c : t.colors) put(w, c);
  w.count(t.indices.size());
  w.u32_array(t.indices.data(), t.indices.size());
}
void put(CdrWriter& w, const SceneEntity& e) {
  put(w, e.timestamp);
  w.string(e.frame_id);
  w.string(e.id);
  w.i32(e.lifetime.sec);
  w.u32(e.lifetime.nsec);
  w.boolean(e.frame_locked);
  w.count(e.metadata.size());
  for (const auto& kv : e.metadata) {
    w.string(kv.key);
    w.string(kv.value);
  }
  w.count(e.arrows.size());
  for (const auto& a : e.arrows) put(w, a);
  w.count(0);  // cubes
  w.count(e.spheres.size());
  for (const auto& s : e.spheres) put(w, s);
  w.count(0);  // cylinders
  w.count(e.lines.size());
  for (const auto& l : e.lines) put(w, l);
  w.count(e.triangles.size());
  for (const auto& t : e.triangles) put(w, t);
  w.count(0);  // texts
  w.count(0);  // models
}

}  // namespace

void encode(const SceneUpdate& m, std::vector<std::uint8_t>& out) {
  CdrWriter w(out);
  w.count(m.deletions.size());
  for (const auto& d : m.deletions) {
    put(w, d.timestamp);
    w.u32(static_cast<std::uint32_t>(d.type));
    w.string(d.id);
  }
  w.count(m.entities.size());
  for (const auto& e : m.entities) put(w, e);
}

void encode(const FrameTransform& m, std::vector<std::uint8_t>& out) {
  CdrWriter w(out);
  put(w, m.timestamp);
  w.string(m.parent_frame_id);
  w.string(m.child_frame_id);
  put(w, m.translation);
  put(w, m.rotation);
}

// ---- decoding -------------------------------------------------------------------------------
namespace {

// Smallest encoded size of one element, for CdrReader::count's plausibility check.
constexpr std::size_t kPoseBytes = 7 * 8, kColorBytes = 4 * 8, kVectorBytes = 3 * 8;

void get(CdrReader& r, Time& t) {
  t.sec = r.u32();
  t.nsec = r.u32();
}
void get(CdrReader& r, Vector3& v) {
  v.x = r.f64();
  v.y = r.f64();
  v.z = r.f64();
}
void get(CdrReader& r, Quaternion& q) {
  q.x = r.f64();
  q.y = r.f64();
  q.z = r.f64();
  q.w = r.f64();
}
void get(CdrReader& r, Pose& p) {
  get(r, p.position);
  get(r, p.orientation);
}
void get(CdrReader& r, Color& c) {
  c.r = r.f64();
  c.g = r.f64();
  c.b = r.f64();
  c.a = r.f64();
}
void get_points(CdrReader& r, std::vector<Point3>& v) {
  v.resize(r.count(kVectorBytes, "points"));
  for (auto& p : v) get(r, p);
}
void get_colors(CdrReader& r, std::vector<Color>& v) {
  v.resize(r.count(kColorBytes, "colors"));
  for (auto& c : v) get(r, c);
}
void get_indices(CdrReader& r, std::vector<std::uint32_t>& v) {
  v.resize(r.count(4, "indices"));
  for (auto& i : v) i = r.u32();
}
void get(CdrReader& r, LinePrimitive& l) {
  l.type = static_cast<LineType>(r.enumeration(2, "LineType"));
  get(r, l.pose);
  l.thickness = r.f64();
  l.scale_invariant = r.boolean();
  get_points(r, l.points);
  get(r, l.color);
  get_colors(r, l.colors);
  get_indices(r, l.indices);
}

// The primitives kudaku does not emit: read to validate and skip them.
std::size_t skip_others(CdrReader& r, int kind) {
  // kind: 0 cubes, 1 cylinders, 2 triangles, 3 texts, 4 models
  static constexpr std::size_t kMin[5] = {kPoseBytes + kVectorBytes + kColorBytes,
                                          kPoseBytes + kVectorBytes + 16 + kColorBytes,
                                          kPoseBytes + 4 + kColorBytes + 8,
                                          kPoseBytes + 15 + kColorBytes,
                                          kPoseBytes + kVectorBytes + kColorBytes + 13};
  static constexpr const char* kName[5] = {"cubes", "cylinders", "triangles", "texts", "models"};
  const std::size_t n = r.count(kMin[kind], kName[kind]);
  Pose pose;
  Vector3 v;
  Color c;
  std::vector<Point3> points;
  std::vector<Color> colors;
  std::vector<std::uint32_t> indices;
  for (std::size_t i = 0; i < n && r.ok(); ++i) {
    get(r, pose);
    switch (kind) {
      case 0:  // CubePrimitive: size, color
        get(r, v);
        get(r, c);
        break;
      case 1:  // CylinderPrimitive: size, bottom_scale, top_scale, color
        get(r, v);
        r.f64();
        r.f64();
        get(r, c);
        break;
      case 2:  // TriangleListPrimitive: points, color, colors, indices
        get_points(r, points);
        get(r, c);
        get_colors(r, colors);
        get_indices(r, indices);
        break;
      case 3:  // TextPrimitive: billboard, font_size, scale_invariant, color, text
        r.boolean();
        r.f64();
        r.boolean();
        get(r, c);
        r.string();
        break;
      default: {  // ModelPrimitive: scale, color, override_color, url, media_type, data
        get(r, v);
        get(r, c);
        r.boolean();
        r.string();
        r.string();
        const std::size_t bytes = r.count(1, "model data");
        for (std::size_t b = 0; b < bytes && r.ok(); ++b) r.u8();
      }
    }
  }
  return r.ok() ? n : 0;
}

void get(CdrReader& r, SceneEntity& e) {
  get(r, e.timestamp);
  e.frame_id = r.string();
  e.id = r.string();
  e.lifetime.sec = r.i32();
  e.lifetime.nsec = r.u32();
  e.frame_locked = r.boolean();
  e.metadata.resize(r.count(10, "metadata"));
  for (auto& kv : e.metadata) {
    kv.key = r.string();
    kv.value = r.string();
  }
  e.arrows.resize(r.count(kPoseBytes + 32 + kColorBytes, "arrows"));
  for (auto& a : e.arrows) {
    get(r, a.pose);
    a.shaft_length = r.f64();
    a.shaft_diameter = r.f64();
    a.head_length = r.f64();
    a.head_diameter = r.f64();
    get(r, a.color);
  }
  e.other_primitives = skip_others(r, 0);
  e.spheres.resize(r.count(kPoseBytes + kVectorBytes + kColorBytes, "spheres"));
  for (auto& s : e.spheres) {
    get(r, s.pose);
    get(r, s.size);
    get(r, s.color);
  }
  e.other_primitives += skip_others(r, 1);
  e.lines.resize(r.count(4 + kPoseBytes + 9 + 4 + kColorBytes + 8, "lines"));
  for (auto& l : e.lines) get(r, l);
  e.triangles.resize(r.count(kPoseBytes + 4 + kColorBytes + 8, "triangles"));
  for (auto& t : e.triangles) {
    get(r, t.pose);
    get_points(r, t.points);
    get(r, t.color);
    get_colors(r, t.colors);
    get_indices(r, t.indices);
  }
  for (int kind = 3; kind <= 4; ++kind) e.other_primitives += skip_others(r, kind);
}

bool finish(CdrReader& r, std::string& error) {
  // Up to 7 bytes of trailing padding (writers may pad the body to a multiple of 4 or 8).
  if (r.ok() && r.remaining() >= 8)
    r.fail(std::to_string(r.remaining()) + " bytes after the end of the message");
  if (!r.ok()) {
    error = r.error();
    return false;
  }
  return true;
}

}  // namespace

bool decode(std::span<const std::uint8_t> bytes, SceneUpdate& m, std::string& error) {
  CdrReader r(bytes);
  SceneUpdate out;
  out.deletions.resize(r.count(16, "deletions"));
  for (auto& d : out.deletions) {
    get(r, d.timestamp);
    d.type = static_cast<DeletionType>(r.enumeration(1, "SceneEntityDeletionType"));
    d.id = r.string();
  }
  out.entities.resize(r.count(8 + 10 + 9 + 9 * 4, "entities"));
  for (auto& e : out.entities) {
    if (!r.ok()) break;
    get(r, e);
  }
  if (!finish(r, error)) return false;
  m = std::move(out);
  return true;
}

bool decode(std::span<const std::uint8_t> bytes, FrameTransform& m, std::string& error) {
  CdrReader r(bytes);
  FrameTransform out;
  get(r, out.timestamp);
  out.parent_frame_id = r.string();
  out.child_frame_id = r.string();
  get(r, out.translation);
  get(r, out.rotation);
  if (!finish(r, error)) return false;
  m = std::move(out);
  return true;
}

}  // namespace kudaku::foxglove
