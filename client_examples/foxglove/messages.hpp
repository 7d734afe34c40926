// The Foxglove well-known messages kudaku emits (foxglove::SceneUpdate, foxglove::FrameTransform),
// as plain structs, with their CDR encoding and a checked decoding (docs/foxglove.md). The
// member order is that of foxglove_scene.idl, which tests/recording/check_foxglove.cjs checks
// against Foxglove's published definitions.
//
// SceneEntity holds the four primitive kinds kudaku uses (arrows, spheres, lines, triangle lists).
// Its other sequences (cubes, cylinders, texts, models) are encoded empty; decode() reads and
// validates them when present and counts them in SceneEntity::other_primitives.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace kudaku::foxglove {

/// The OMG IDL text of foxglove_scene.idl, embedded at build time: the schema data of every
/// derived channel.
std::string_view foxglove_idl_text() noexcept;

inline constexpr std::string_view kSceneUpdateSchema = "foxglove::SceneUpdate";
inline constexpr std::string_view kFrameTransformSchema = "foxglove::FrameTransform";

struct Time {
  std::uint32_t sec = 0;
  std::uint32_t nsec = 0;
};
/// Nanoseconds since the Unix epoch (negative: zero) as Time.
Time time_from_ns(std::int64_t unix_ns) noexcept;
std::int64_t time_to_ns(const Time& t) noexcept;

struct Duration {
  std::int32_t sec = 0;
  std::uint32_t nsec = 0;
};

struct Vector3 {
  double x = 0, y = 0, z = 0;
};
using Point3 = Vector3;  // the same three doubles

struct Quaternion {
  double x = 0, y = 0, z = 0, w = 1;
};

struct Pose {
  Vector3 position;
  Quaternion orientation;
};

/// Linear RGBA, 0..1.
struct Color {
  double r = 1, g = 1, b = 1, a = 1;
};

struct KeyValuePair {
  std::string key, value;
};

/// An arrow from pose.position along the pose's +x axis: shaft, then head.
struct ArrowPrimitive {
  Pose pose;
  double shaft_length = 0, shaft_diameter = 0, head_length = 0, head_diameter = 0;
  Color color;
};

/// size: the diameters along the pose's x, y, z.
struct SpherePrimitive {
  Pose pose;
  Vector3 size;
  Color color;
};

enum class LineType : std::uint32_t { kLineStrip = 0, kLineLoop = 1, kLineList = 2 };

struct LinePrimitive {
  LineType type = LineType::kLineList;
  Pose pose;
  double thickness = 1;
  bool scale_invariant = true;  ///< thickness in screen pixels
  std::vector<Point3> points;
  Color color;                  ///< used when colors is empty
  std::vector<Color> colors;
  std::vector<std::uint32_t> indices;  ///< into points; empty: 0..N-1
};

/// Triangles: every three indices (or, with indices empty, every three points) one triangle,
/// counter-clockwise seen from the front. Per-vertex colours when `colors` is not empty.
struct TriangleListPrimitive {
  Pose pose;
  std::vector<Point3> points;
  Color color;
  std::vector<Color> colors;
  std::vector<std::uint32_t> indices;
};

struct SceneEntity {
  Time timestamp;
  std::string frame_id;
  std::string id;
  Duration lifetime;  ///< zero: until replaced or deleted
  bool frame_locked = false;
  std::vector<KeyValuePair> metadata;
  std::vector<ArrowPrimitive> arrows;
  std::vector<SpherePrimitive> spheres;
  std::vector<LinePrimitive> lines;
  std::vector<TriangleListPrimitive> triangles;
  /// Decoding only: cubes, cylinders, texts and models read (and dropped).
  std::size_t other_primitives = 0;
};

enum class DeletionType : std::uint32_t { kMatchingId = 0, kAll = 1 };

struct SceneEntityDeletion {
  Time timestamp;
  DeletionType type = DeletionType::kMatchingId;
  std::string id;
};

struct SceneUpdate {
  std::vector<SceneEntityDeletion> deletions;
  std::vector<SceneEntity> entities;
};

struct FrameTransform {
  Time timestamp;
  std::string parent_frame_id, child_frame_id;
  Vector3 translation;
  Quaternion rotation;
};

/// Encapsulation header and CDR body into `out` (cleared first).
void encode(const SceneUpdate& m, std::vector<std::uint8_t>& out);
void encode(const FrameTransform& m, std::vector<std::uint8_t>& out);

/// Decodes CDR (as encode() writes it, or any plain little-endian CDR of the type) into `m`.
/// Every length is checked against the buffer; on malformed input returns false with the
/// reason in `error`. More than 7 bytes after the message (more than padding) are refused too.
bool decode(std::span<const std::uint8_t> bytes, SceneUpdate& m, std::string& error);
bool decode(std::span<const std::uint8_t> bytes, FrameTransform& m, std::string& error);

/// The value of metadata key `key`, or "" when absent.
std::string_view metadata_value(const SceneEntity& e, std::string_view key) noexcept;

}  // namespace kudaku::foxglove
