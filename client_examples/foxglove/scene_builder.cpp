#include "foxglove/scene_builder.hpp"

#include "dds/kudaku_dds.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <limits>

namespace kudaku::foxglove {

namespace {

// Larger lattices than this are refused as implausible (a hostile topology must not make the
// builder allocate without bound).
constexpr std::uint32_t kMaxMasses = 10'000'000;

const char* outcome_name(std::uint8_t o) {
  static constexpr const char* kNames[] = {"stability", "crack", "crush", "disunion", "smash", "dent"};
  return o < std::size(kNames) ? kNames[o] : "?";
}

std::string flag_names(std::uint32_t flags) {
  static constexpr std::pair<std::uint32_t, const char*> kFlags[] = {
      {kudaku_TOOL_FLAG_CLAMPED, "CLAMPED"},
      {kudaku_TOOL_FLAG_WATCHDOG, "WATCHDOG"},
      {kudaku_TOOL_FLAG_REJECTED_INPUT, "REJECTED_INPUT"},
      {kudaku_TOOL_FLAG_DISENGAGED, "DISENGAGED"},
      {kudaku_TOOL_FLAG_RATE_LIMITED, "RATE_LIMITED"}};
  std::string s;
  for (const auto& [bit, name] : kFlags)
    if ((flags & bit) != 0) s += (s.empty() ? "" : " ") + std::string(name);
  return s;
}

std::string num(double v) {
  char s[32];
  std::snprintf(s, sizeof s, "%.6g", v);
  return s;
}

bool finite3(double x, double y, double z) {
  return std::isfinite(x) && std::isfinite(y) && std::isfinite(z);
}

// The rotation taking +x onto the unit vector d (an arrow's orientation).
Quaternion rotation_from_x(const Vector3& d) {
  if (d.x < -1.0 + 1e-12) return {0, 0, 1, 0};  // opposite: half a turn about z
  Quaternion q{0.0, -d.z, d.y, 1.0 + d.x};      // axis x cross d, angle from the half-way vector
  const double n = std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
  return {q.x / n, q.y / n, q.z / n, q.w / n};
}

// Per body or tool: the last kept sample, to thin by frame of simulated time.
struct KeptSample {
  std::uint32_t generation = 0;
  std::uint64_t tick = 0;
  std::int64_t frame = 0;
};

}  // namespace

std::string validate(const SceneOptions& o) {
  if (!(o.rate_hz >= 0 && o.rate_hz <= 1000))
    return "scene rate " + num(o.rate_hz) + " Hz is not in 0..1000 (0: every sample)";
  if (!(o.force_scale_m_per_n > 0 && o.force_scale_m_per_n <= 10))
    return "force scale " + num(o.force_scale_m_per_n) + " m/N is not in (0, 10]";
  if (!(o.line_width_px > 0 && o.line_width_px <= 100))
    return "line width " + num(o.line_width_px) + " px is not in (0, 100]";
  if (!(o.mass_diameter_spacings > 0 && o.mass_diameter_spacings <= 2))
    return "mass diameter " + num(o.mass_diameter_spacings) + " spacings is not in (0, 2]";
  if (o.world_frame.empty()) return "the world frame name is empty";
  return {};
}

struct SceneBuilder::Impl {
  struct Body {
    std::uint32_t generation = 0;
    std::string name;
    bool is_tool = false;
    std::uint32_t mass_count = 0;
    double spacing_m = 0.01;
    std::uint32_t topology_springs = 0;           // springs of the topology, as sent
    std::vector<std::uint32_t> spring_index;      // kept springs: index into the topology's
    std::vector<std::uint32_t> spring_a, spring_b;
    bool has_centroid = false;
    Vector3 centroid;
  };

  bool have_generation = false;
  std::uint32_t generation = 0;
  double dt_s = 0.001;
  std::map<std::uint32_t, Body> bodies;
  std::map<std::uint32_t, KeptSample> kept_states, kept_feedback, kept_inputs;
  std::map<std::uint32_t, Vector3> tool_targets;  // latest ToolInput position per tool

  dds::Sample<kudaku_BodyTopology> topology;
  dds::Sample<kudaku_BodyState> state;
  dds::Sample<kudaku_SceneInfo> scene_info;
  dds::Sample<kudaku_BodySurface> surface_sample;
  struct Surface {
    client::BodySurfaceMesh mesh;
    std::uint32_t max_mass = 0;  // largest mass index + 1
  };
  std::map<std::uint32_t, Surface> surfaces;  // per body id, kept apart from the topology
  std::vector<std::uint8_t> yielded, attached;  // per mass (scratch of a body's entity)

  // Scratch, reused from message to message.
  SceneUpdate update;
  std::vector<std::int64_t> remap;
  std::vector<Point3> positions;
  std::vector<std::uint8_t> position_ok;
};

SceneBuilder::SceneBuilder(SceneOptions options)
    : impl_(std::make_unique<Impl>()), options_(std::move(options)) {}
SceneBuilder::~SceneBuilder() = default;

namespace {

// Whether a sample at `tick` starts a new frame of `rate_hz` for its key (and remember it).
bool admit(std::map<std::uint32_t, KeptSample>& kept, std::uint32_t key, std::uint32_t generation,
           std::uint64_t tick, double dt_s, double rate_hz) {
  if (rate_hz <= 0) return true;
  const double frames_per_tick = dt_s * rate_hz;
  const auto frame =
      static_cast<std::int64_t>(std::floor(static_cast<double>(tick) * frames_per_tick));
  auto it = kept.find(key);
  if (it != kept.end() && it->second.generation == generation && tick >= it->second.tick &&
      frame == it->second.frame)
    return false;
  kept[key] = {generation, tick, frame};
  return true;
}

void push(std::vector<DerivedMessage>& out, SceneStats& stats, SceneChannel ch,
          std::int64_t time_ns, const auto& message) {
  DerivedMessage m;
  m.channel = ch;
  m.time_ns = time_ns;
  encode(message, m.cdr);
  ++stats.messages[static_cast<std::size_t>(ch)];
  stats.bytes[static_cast<std::size_t>(ch)] += m.cdr.size();
  out.push_back(std::move(m));
}

}  // namespace

bool SceneBuilder::on_sample(std::string_view topic, std::span<const std::uint8_t> cdr,
                             std::int64_t source_time_ns, std::vector<DerivedMessage>& out) {
  Impl& s = *impl_;
  std::string error;
  const Time stamp = time_from_ns(source_time_ns);

  if (topic == kudaku_TOPIC_SCENE_INFO) {
    if (!dds::decode(cdr, s.scene_info, error)) {
      ++stats_.undecodable;
      return true;
    }
    const double dt = s.scene_info->dt;
    if (std::isfinite(dt) && dt > 0 && dt <= 1) s.dt_s = dt;
    return true;
  }

  if (topic == kudaku_TOPIC_BODY_SURFACE) {
    if (!dds::decode(cdr, s.surface_sample, error)) {
      ++stats_.undecodable;
      return true;
    }
    Impl::Surface& sf = s.surfaces[s.surface_sample->body_id];
    const auto r = sf.mesh.apply(*s.surface_sample, std::numeric_limits<std::uint32_t>::max());
    using R = client::BodySurfaceMesh::Result;
    if (r == R::kApplied) {
      sf.max_mass = 0;
      for (const auto& t : sf.mesh.triangles())
        for (const std::uint32_t m : t.mass) sf.max_mass = std::max(sf.max_mass, m + 1);
    } else if (r == R::kGap || r == R::kInvalid) {
      ++stats_.surfaces_refused;
    }
    return true;
  }

  if (topic == kudaku_TOPIC_BODY_TOPOLOGY) {
    if (!dds::decode(cdr, s.topology, error)) {
      ++stats_.undecodable;
      return true;
    }
    const kudaku_BodyTopology& t = *s.topology;
    if (t.mass_count > kMaxMasses) {
      ++stats_.topologies_refused;
      return true;
    }
    if (!s.have_generation || t.generation != s.generation) {
      // A new scene (load or reset): forget the old one and clear what Foxglove shows of it.
      const bool had_scene = s.have_generation;
      s.have_generation = true;
      s.generation = t.generation;
      // The tools' state stays: their streams go on across a reset (ticks restarting is a new
      // frame for admit()), and the commanded position keeps the arrow in place meanwhile.
      s.bodies.clear();
      s.kept_states.clear();
      ++stats_.generations;
      if (had_scene) {
        SceneUpdate clear;
        clear.deletions.push_back({stamp, DeletionType::kAll, ""});
        for (const SceneChannel c : {SceneChannel::kBodies, SceneChannel::kTools})
          if (wanted(c)) push(out, stats_, c, source_time_ns, clear);
      }
    }
    Impl::Body b;
    b.generation = t.generation;
    b.name = t.name != nullptr ? t.name : "";
    b.is_tool = t.is_tool;
    b.mass_count = t.mass_count;
    if (std::isfinite(t.spacing) && t.spacing > 0 && t.spacing < 1e3) b.spacing_m = t.spacing;
    b.topology_springs = t.springs._length;
    b.spring_a.reserve(t.springs._length);
    b.spring_b.reserve(t.springs._length);
    b.spring_index.reserve(t.springs._length);
    for (std::uint32_t i = 0; i < t.springs._length; ++i) {
      const kudaku_SpringPair& p = t.springs._buffer[i];
      if (p.a >= b.mass_count || p.b >= b.mass_count) {
        ++stats_.springs_dropped;
        continue;
      }
      b.spring_index.push_back(i);
      b.spring_a.push_back(p.a);
      b.spring_b.push_back(p.b);
    }
    s.bodies[t.body_id] = std::move(b);
    return true;
  }

  if (topic == kudaku_TOPIC_BODY_STATE) {
    if (!dds::decode(cdr, s.state, error)) {
      ++stats_.undecodable;
      return true;
    }
    const kudaku_BodyState& st = *s.state;
    const auto it = s.bodies.find(st.body_id);
    const bool matched = it != s.bodies.end() && it->second.generation == st.generation &&
                         st.positions._length == it->second.mass_count &&
                         st.spring_state._length == it->second.topology_springs;
    if (!matched) ++stats_.states_unmatched;
    const bool keep = admit(s.kept_states, st.body_id, st.generation, st.tick, s.dt_s,
                            options_.rate_hz);
    if (!matched) return keep;
    Impl::Body& b = it->second;

    // Positions: non-finite ones are left out (their springs and spheres with them).
    const std::uint32_t n = b.mass_count;
    s.positions.resize(n);
    s.position_ok.assign(n, 0);
    Vector3 sum;
    std::uint32_t finite_count = 0;
    for (std::uint32_t i = 0; i < n; ++i) {
      const kudaku_Point3f& p = st.positions._buffer[i];
      if (!finite3(p.x, p.y, p.z)) {
        ++stats_.nonfinite;
        s.positions[i] = {};
        continue;
      }
      s.positions[i] = {p.x, p.y, p.z};
      s.position_ok[i] = 1;
      sum.x += p.x;
      sum.y += p.y;
      sum.z += p.z;
      ++finite_count;
    }
    if (b.is_tool) {
      b.has_centroid = finite_count > 0;
      if (b.has_centroid)
        b.centroid = {sum.x / finite_count, sum.y / finite_count, sum.z / finite_count};
    }
    if (!keep) {
      ++stats_.states_thinned;
      return false;
    }
    if (!wanted(SceneChannel::kBodies)) return true;

    SceneUpdate& u = s.update;
    u.deletions.clear();
    u.entities.resize(1);
    SceneEntity& e = u.entities[0];
    e.timestamp = stamp;
    e.frame_id = options_.world_frame;
    e.id = "body_" + std::to_string(st.body_id);
    e.lifetime = {};
    e.frame_locked = false;
    e.arrows.clear();

    // The surface, when one of this body's generation is held whose masses all have positions.
    e.triangles.clear();
    const client::BodySurfaceMesh* surf = nullptr;
    if (options_.solid) {
      const auto sf = s.surfaces.find(st.body_id);
      if (sf != s.surfaces.end() && sf->second.mesh.valid() &&
          sf->second.mesh.generation() == st.generation && sf->second.max_mass <= n &&
          !sf->second.mesh.triangles().empty())
        surf = &sf->second.mesh;
    }
    if (surf != nullptr) {
      s.yielded.assign(n, 0);
      for (std::size_t k = 0; k < b.spring_a.size(); ++k)
        if (st.spring_state._buffer[b.spring_index[k]] == kudaku_SPRING_YIELDED)
          s.yielded[b.spring_a[k]] = s.yielded[b.spring_b[k]] = 1;
      for (const std::uint8_t kind : {std::uint8_t{kudaku_SURFACE_OUTSIDE}, std::uint8_t{kudaku_SURFACE_CRACK}}) {
        TriangleListPrimitive tl;
        const Color base = b.is_tool ? kToolSurfaceColor
                           : kind == kudaku_SURFACE_CRACK ? kCrackColor
                                                          : kSurfaceColor;
        tl.color = base;
        const Color tinted{base.r + kYieldedTint * (kYieldedColor.r - base.r),
                           base.g + kYieldedTint * (kYieldedColor.g - base.g),
                           base.b + kYieldedTint * (kYieldedColor.b - base.b), 1.0};
        s.remap.assign(n, -1);
        for (const client::SurfaceTri& t : surf->triangles()) {
          if (t.kind != kind) continue;
          if (!s.position_ok[t.mass[0]] || !s.position_ok[t.mass[1]] || !s.position_ok[t.mass[2]])
            continue;
          for (const std::uint32_t m : t.mass) {
            if (s.remap[m] < 0) {
              s.remap[m] = static_cast<std::int64_t>(tl.points.size());
              tl.points.push_back(s.positions[m]);
              tl.colors.push_back(s.yielded[m] && !b.is_tool ? tinted : base);
            }
            tl.indices.push_back(static_cast<std::uint32_t>(s.remap[m]));
          }
        }
        if (!tl.indices.empty()) e.triangles.push_back(std::move(tl));
      }
    }
    const bool wire = surf == nullptr || options_.wire;

    // Springs: one LINE_LIST per drawn state, each with only the points it uses.
    std::uint32_t counts[3] = {0, 0, 0};
    e.lines.clear();
    for (int kind = 0; kind < 2; ++kind) {
      const std::uint8_t drawn = kind == 0 ? kudaku_SPRING_ELASTIC : kudaku_SPRING_YIELDED;
      LinePrimitive line;
      line.type = LineType::kLineList;
      line.thickness = options_.line_width_px;
      line.scale_invariant = true;
      line.color = kind == 1 ? kYieldedColor : b.is_tool ? kToolSpringColor : kElasticColor;
      s.remap.assign(n, -1);
      for (std::size_t k = 0; k < b.spring_a.size(); ++k) {
        std::uint8_t state = st.spring_state._buffer[b.spring_index[k]];
        if (state > kudaku_SPRING_BROKEN) state = kudaku_SPRING_BROKEN;  // unknown: not drawn
        if (kind == 0) ++counts[state];
        if (state != drawn) continue;
        const std::uint32_t a = b.spring_a[k], c = b.spring_b[k];
        if (!s.position_ok[a] || !s.position_ok[c]) continue;
        for (const std::uint32_t m : {a, c}) {
          if (s.remap[m] < 0) {
            s.remap[m] = static_cast<std::int64_t>(line.points.size());
            line.points.push_back(s.positions[m]);
          }
          line.indices.push_back(static_cast<std::uint32_t>(s.remap[m]));
        }
      }
      if (!line.indices.empty() && wire) e.lines.push_back(std::move(line));
    }

    e.spheres.clear();
    // Drawn solid, the masses without springs (debris a break left) are still spheres.
    if (!wire) {
      s.attached.assign(n, 0);
      for (std::size_t k = 0; k < b.spring_a.size(); ++k)
        if (st.spring_state._buffer[b.spring_index[k]] != kudaku_SPRING_BROKEN)
          s.attached[b.spring_a[k]] = s.attached[b.spring_b[k]] = 1;
    }
    if (options_.masses || !wire) {
      const double d = options_.mass_diameter_spacings * b.spacing_m;
      e.spheres.reserve(wire ? n : 0);
      for (std::uint32_t i = 0; i < n; ++i) {
        if (!s.position_ok[i] || (!wire && s.attached[i])) continue;
        SpherePrimitive sp;
        sp.pose.position = s.positions[i];
        sp.size = {d, d, d};
        sp.color = b.is_tool ? kToolMassColor : kMassColor;
        e.spheres.push_back(sp);
      }
    }

    e.metadata = {{"name", b.name},
                  {"body_id", std::to_string(st.body_id)},
                  {"generation", std::to_string(st.generation)},
                  {"tick", std::to_string(st.tick)},
                  {"tool", b.is_tool ? "true" : "false"},
                  {"outcome", outcome_name(st.outcome)},
                  {"fragments", std::to_string(st.fragment_count)},
                  {"springs_elastic", std::to_string(counts[0])},
                  {"springs_yielded", std::to_string(counts[1])},
                  {"springs_broken", std::to_string(counts[2])}};
    // Which surface the triangles are (kudaku/BodySurface), so its drawing can be traced to it.
    if (surf != nullptr) {
      e.metadata.push_back({"surface_revision", std::to_string(surf->revision())});
      e.metadata.push_back({"surface_triangles", std::to_string(surf->triangles().size())});
    }
    push(out, stats_, SceneChannel::kBodies, source_time_ns, u);
    return true;
  }

  if (topic == kudaku_TOPIC_TOOL_FEEDBACK) {
    dds::Sample<kudaku_ToolFeedback> f;  // fixed size: no heap
    if (!dds::decode(cdr, f, error)) {
      ++stats_.undecodable;
      return true;
    }
    const kudaku_ToolFeedback& fb = *f;
    if (!admit(s.kept_feedback, fb.tool_id, 0, fb.tick, s.dt_s, options_.rate_hz) ||
        !wanted(SceneChannel::kTools))
      return true;

    SceneUpdate& u = s.update;
    u.deletions.clear();
    u.entities.resize(1);
    SceneEntity& e = u.entities[0];
    e.timestamp = stamp;
    e.frame_id = options_.world_frame;
    e.id = "tool_" + std::to_string(fb.tool_id);
    e.lifetime = {};
    e.frame_locked = false;
    e.lines.clear();
    e.spheres.clear();
    e.arrows.clear();
    const Vector3 force{fb.force[0], fb.force[1], fb.force[2]};
    const bool force_ok = finite3(force.x, force.y, force.z);
    if (!force_ok) ++stats_.nonfinite;
    const double magnitude =
        force_ok ? std::sqrt(force.x * force.x + force.y * force.y + force.z * force.z) : 0.0;

    // The tail: the tool body's centroid, or else the commanded position.
    const Vector3* tail = nullptr;
    double spacing_m = 0.01;
    const auto body = s.bodies.find(fb.tool_id);
    if (body != s.bodies.end()) {
      spacing_m = body->second.spacing_m;
      if (body->second.has_centroid) tail = &body->second.centroid;
    }
    const auto target = s.tool_targets.find(fb.tool_id);
    if (tail == nullptr && target != s.tool_targets.end()) tail = &target->second;
    if (tail != nullptr && magnitude > 1e-9) {
      const double length = magnitude * options_.force_scale_m_per_n;
      ArrowPrimitive a;
      a.pose.position = *tail;
      a.pose.orientation =
          rotation_from_x({force.x / magnitude, force.y / magnitude, force.z / magnitude});
      a.shaft_diameter = 0.1 * spacing_m;
      a.head_diameter = 0.25 * spacing_m;
      a.head_length = std::min(0.3 * length, 0.5 * spacing_m);
      a.shaft_length = length - a.head_length;
      a.color = kForceColor;
      e.arrows.push_back(a);
    }
    e.metadata = {{"tool_id", std::to_string(fb.tool_id)},
                  {"tick", std::to_string(fb.tick)},
                  {"force_n", force_ok ? num(force.x) + " " + num(force.y) + " " + num(force.z)
                                       : "non-finite"},
                  {"force_magnitude_n", num(magnitude)},
                  {"contacts", std::to_string(fb.contact_count)},
                  {"flags", flag_names(fb.flags)}};
    push(out, stats_, SceneChannel::kTools, source_time_ns, u);
    return true;
  }

  if (topic == kudaku_TOPIC_TOOL_INPUT) {
    dds::Sample<kudaku_ToolInput> in;
    if (!dds::decode(cdr, in, error)) {
      ++stats_.undecodable;
      return true;
    }
    const kudaku_ToolInput& ti = *in;
    const double* p = ti.position;
    const double* q = ti.orientation;  // w, x, y, z
    const double qn = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (!finite3(p[0], p[1], p[2]) || !std::isfinite(qn) || qn < 1e-6) {
      ++stats_.nonfinite;
      return true;
    }
    s.tool_targets[ti.tool_id] = {p[0], p[1], p[2]};
    if (!admit(s.kept_inputs, ti.tool_id, ti.generation, ti.tick, s.dt_s, options_.rate_hz) ||
        !wanted(SceneChannel::kTransforms))
      return true;
    FrameTransform t;
    t.timestamp = stamp;
    t.parent_frame_id = options_.world_frame;
    t.child_frame_id = "tool_" + std::to_string(ti.tool_id);
    t.translation = {p[0], p[1], p[2]};
    t.rotation = {q[1] / qn, q[2] / qn, q[3] / qn, q[0] / qn};
    push(out, stats_, SceneChannel::kTransforms, source_time_ns, t);
    return true;
  }
  return true;
}

}  // namespace kudaku::foxglove
