#include "foxglove/scene_picture.hpp"

#include "foxglove/scene_builder.hpp"
#include "mcap/reader.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace kudaku::foxglove {

namespace {

render::Rgb rgb(const Color& c) { return {c.r, c.g, c.b}; }

render::Vec3 vec(const Vector3& v) { return {v.x, v.y, v.z}; }

// A point of a primitive's own frame in the entity's frame (kudaku's poses are identity, but
// the rotation and offset are applied as Foxglove would).
render::Vec3 in_frame(const Pose& pose, const Vector3& p) {
  const Quaternion& q = pose.orientation;
  const double n = std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
  const double x = q.x / n, y = q.y / n, z = q.z / n, w = q.w / n;
  const render::Vec3 u(x, y, z), v(p.x, p.y, p.z);
  const render::Vec3 t = 2.0 * u.cross(v);
  return vec(pose.position) + v + w * t + u.cross(t);
}

void apply_update(std::map<std::string, SceneEntity>& shown, const SceneUpdate& u) {
  for (const auto& d : u.deletions) {
    if (d.type == DeletionType::kAll)
      shown.clear();
    else
      shown.erase(d.id);
  }
  for (const auto& e : u.entities) shown[e.id] = e;
}

}  // namespace

SceneAt scene_at(const std::string& path, double at_s) {
  mcap::File file = mcap::read_file(path);
  file.stable_sort_by_log_time();
  SceneAt out;
  out.at_s = at_s;
  if (file.messages.empty()) return out;
  const std::uint64_t first = file.messages.front().log_time;
  for (const auto& m : file.messages) {
    if (at_s >= 0 && static_cast<double>(m.log_time - first) * 1e-9 > at_s) break;
    const mcap::Channel& ch = file.channel(m);
    const bool bodies = ch.topic == kSceneChannels[0].topic;
    const bool tools = ch.topic == kSceneChannels[1].topic;
    if (!bodies && !tools) continue;
    SceneUpdate u;
    std::string error;
    if (!decode(file.data(m), u, error))
      throw std::runtime_error(path + ": " + ch.topic + " message " + std::to_string(m.sequence) +
                               " does not decode: " + error);
    apply_update(bodies ? out.bodies : out.tools, u);
    ++out.updates;
    if (at_s < 0) out.at_s = static_cast<double>(m.log_time - first) * 1e-9;
  }
  return out;
}

render::ScenePrimitives primitives(const SceneAt& scene) {
  render::ScenePrimitives p;
  auto add_entity = [&](const SceneEntity& e) {
    for (const auto& line : e.lines) {
      auto point = [&](std::size_t k) -> const Point3* {
        const std::size_t i = line.indices.empty() ? k : line.indices[k];
        return i < line.points.size() ? &line.points[i] : nullptr;
      };
      const std::size_t n = line.indices.empty() ? line.points.size() : line.indices.size();
      auto colour = [&](std::size_t k) {
        const std::size_t i = line.indices.empty() ? k : line.indices[k];
        return rgb(line.colors.empty() || i >= line.colors.size() ? line.color : line.colors[i]);
      };
      auto segment = [&](std::size_t a, std::size_t b) {
        const Point3 *pa = point(a), *pb = point(b);
        if (pa && pb)
          p.segments.push_back({in_frame(line.pose, *pa), in_frame(line.pose, *pb), colour(a)});
      };
      if (line.type == LineType::kLineList) {
        for (std::size_t k = 0; k + 1 < n; k += 2) segment(k, k + 1);
      } else {
        for (std::size_t k = 0; k + 1 < n; ++k) segment(k, k + 1);
        if (line.type == LineType::kLineLoop && n > 2) segment(n - 1, 0);
      }
    }
    for (const auto& tl : e.triangles) {
      const std::size_t n = tl.indices.empty() ? tl.points.size() : tl.indices.size();
      auto at = [&](std::size_t k) { return tl.indices.empty() ? k : tl.indices[k]; };
      for (std::size_t k = 0; k + 2 < n; k += 3) {
        const std::size_t i[3] = {at(k), at(k + 1), at(k + 2)};
        if (i[0] >= tl.points.size() || i[1] >= tl.points.size() || i[2] >= tl.points.size())
          continue;
        render::Rgb c{0, 0, 0};
        for (const std::size_t v : i) {
          const render::Rgb cv = rgb(tl.colors.empty() || v >= tl.colors.size() ? tl.color : tl.colors[v]);
          c = {c.r + cv.r / 3, c.g + cv.g / 3, c.b + cv.b / 3};
        }
        p.triangles.push_back({in_frame(tl.pose, tl.points[i[0]]), in_frame(tl.pose, tl.points[i[1]]),
                               in_frame(tl.pose, tl.points[i[2]]), c});
      }
    }
    for (const auto& s : e.spheres)
      p.spheres.push_back(
          {vec(s.pose.position), rgb(s.color), (s.size.x + s.size.y + s.size.z) / 3});
    for (const auto& a : e.arrows) {
      const double length = a.shaft_length + a.head_length;
      p.arrows.push_back({vec(a.pose.position), in_frame(a.pose, {length, 0, 0}), rgb(a.color),
                          a.head_length});
    }
  };
  char line[256];
  for (const auto& [id, e] : scene.bodies) {
    add_entity(e);
    std::snprintf(line, sizeof line, "%s: tick %s, %s, springs %s elastic, %s yielded, %s broken",
                  std::string(metadata_value(e, "name")).c_str(),
                  std::string(metadata_value(e, "tick")).c_str(),
                  std::string(metadata_value(e, "outcome")).c_str(),
                  std::string(metadata_value(e, "springs_elastic")).c_str(),
                  std::string(metadata_value(e, "springs_yielded")).c_str(),
                  std::string(metadata_value(e, "springs_broken")).c_str());
    p.notes.push_back(line);
  }
  for (const auto& [id, e] : scene.tools) {
    add_entity(e);
    std::snprintf(line, sizeof line, "%s: force %s N (%s), %s contacts", id.c_str(),
                  std::string(metadata_value(e, "force_magnitude_n")).c_str(),
                  std::string(metadata_value(e, "force_n")).c_str(),
                  std::string(metadata_value(e, "contacts")).c_str());
    p.notes.push_back(line);
  }
  std::snprintf(line, sizeof line, "foxglove/bodies + foxglove/tools at %.2f s (%llu updates)",
                scene.at_s, static_cast<unsigned long long>(scene.updates));
  p.title = line;
  p.legend = {{rgb(kSurfaceColor), "surface"},
              {rgb(kCrackColor), "crack faces"},
              {rgb(kElasticColor), "elastic spring"},
              {rgb(kYieldedColor), "yielded spring"},
              {rgb(kToolSpringColor), "tool spring"},
              {rgb(kForceColor), "tool force"}};
  return p;
}

}  // namespace kudaku::foxglove
