// The derived scene channels (docs/foxglove.md): kudaku's native samples in, Foxglove
// well-known messages out, shared by kudaku-record and kudaku-bridge.
//
//   foxglove/bodies  foxglove::SceneUpdate     per body: its surface (kudaku/BodySurface) as
//                                              two TriangleListPrimitives (outside, crack faces)
//                                              with per-vertex colours (yielded tint); with
//                                              `wire`, or for a body with no surface yet, its
//                                              springs as two LINE_LIST lines (elastic or tool
//                                              colour, yielded red; broken springs left out) and
//                                              masses as spheres
//   foxglove/tools   foxglove::SceneUpdate     per tool: its force as an arrow from the tool
//                                              body's centroid
//   foxglove/tf      foxglove::FrameTransform  per tool: world -> tool_<id>, the commanded pose
//
// Inputs are the serialized samples exactly as DDS delivers them (and kudaku-record stores
// them), decoded and checked here: a sample that does not decode, a state whose sizes or
// generation do not match its body's topology, a spring naming a mass out of range, a
// non-finite number: each is dropped or left out and counted, never passed on.
//
// A BodyTopology of another generation than the last one (a scene load or reset, or another
// server) starts a new scene: both SceneUpdate channels get a deletion of every entity first.
//
// Thinning: BodyState, ToolFeedback and ToolInput are sampled at `rate_hz` of simulated time.
// A sample is kept when its tick starts a new frame, frame = floor(tick * dt * rate_hz) (dt
// from SceneInfo, 1 ms until one arrives), per body or tool: the same ticks for every body, a
// steady rate whatever the server's state_every, and nothing while paused. rate_hz 0 keeps
// every sample.
#pragma once

#include "foxglove/messages.hpp"
#include "kudaku.h"
#include "kudaku_client/surface.hpp"

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace kudaku::foxglove {

enum class SceneChannel : std::uint8_t { kBodies = 0, kTools = 1, kTransforms = 2 };
inline constexpr std::size_t kSceneChannelCount = 3;

struct SceneChannelInfo {
  const char* topic;
  std::string_view schema_name;
};
inline constexpr std::array<SceneChannelInfo, kSceneChannelCount> kSceneChannels = {{
    {"foxglove/bodies", kSceneUpdateSchema},
    {"foxglove/tools", kSceneUpdateSchema},
    {"foxglove/tf", kFrameTransformSchema},
}};

/// The colours of the derived messages: kudaku-view's and server/render's (docs/viewer.md).
inline constexpr Color kElasticColor{0.0, 0.78, 0.82, 1.0};
inline constexpr Color kYieldedColor{0.92, 0.12, 0.10, 1.0};
inline constexpr Color kToolSpringColor{0.70, 0.70, 0.76, 1.0};
inline constexpr Color kMassColor{0.85, 0.87, 0.90, 1.0};
inline constexpr Color kToolMassColor{0.95, 0.75, 0.30, 1.0};
inline constexpr Color kForceColor{1.0, 0.85, 0.10, 1.0};
inline constexpr Color kSurfaceColor{0.62, 0.70, 0.78, 1.0};      // solids: the outside
inline constexpr Color kCrackColor{0.96, 0.62, 0.16, 1.0};        // faces a break exposed
inline constexpr Color kToolSurfaceColor{0.70, 0.70, 0.76, 1.0};
inline constexpr double kYieldedTint = 0.55;  // share of kYieldedColor at a yielded mass

/// The native topics without which there is nothing to draw (the others, ToolFeedback,
/// ToolInput and SceneInfo, add the tools and the tick length when they are there).
inline constexpr std::array<const char*, 2> kSceneRequiredTopics = {kudaku_TOPIC_BODY_TOPOLOGY,
                                                                    kudaku_TOPIC_BODY_STATE};

struct SceneOptions {
  double rate_hz = 30.0;              ///< frames per second of simulated time; 0: every sample
  double force_scale_m_per_n = 0.05;  ///< arrow length per newton of tool force
  bool masses = true;                 ///< masses as spheres (false: springs only)
  /// Bodies with a surface as triangle lists (kudaku/BodySurface); false: the wire frame only.
  bool solid = true;
  /// The wire frame (springs, masses) of bodies drawn solid too.
  bool wire = false;
  double line_width_px = 2.0;         ///< spring lines, screen pixels
  double mass_diameter_spacings = 0.15;  ///< sphere diameter, in lattice spacings
  std::string world_frame = "world";
};

/// Checks a SceneOptions; returns "" or what is wrong (field, value, allowed range).
std::string validate(const SceneOptions& o);

/// One message of a derived channel. `time_ns` is the source sample's DDS source timestamp
/// (wall clock, Unix epoch), also the message's own timestamp fields.
struct DerivedMessage {
  SceneChannel channel = SceneChannel::kBodies;
  std::int64_t time_ns = 0;
  std::vector<std::uint8_t> cdr;
};

/// What became of the inputs, for summaries and tests.
struct SceneStats {
  std::uint64_t undecodable = 0;      ///< samples that did not decode (malformed CDR)
  /// BodyState without a topology of its generation, or of other sizes than it
  std::uint64_t states_unmatched = 0;
  std::uint64_t states_thinned = 0;   ///< BodyState dropped by the rate
  std::uint64_t topologies_refused = 0;  ///< BodyTopology of more than 10 million masses
  std::uint64_t springs_dropped = 0;  ///< topology springs naming a mass out of range
  std::uint64_t nonfinite = 0;        ///< masses, forces or poses left out for a NaN or infinity
  std::uint64_t generations = 0;      ///< scene changes seen (each clears the scene)
  /// BodySurface samples refused (malformed) or that did not follow the revision held
  std::uint64_t surfaces_refused = 0;
  std::array<std::uint64_t, kSceneChannelCount> messages{};
  std::array<std::uint64_t, kSceneChannelCount> bytes{};
};

class SceneBuilder {
 public:
  explicit SceneBuilder(SceneOptions options = {});
  ~SceneBuilder();
  SceneBuilder(const SceneBuilder&) = delete;
  SceneBuilder& operator=(const SceneBuilder&) = delete;

  /// Feeds one native sample of `topic` (encapsulation header + CDR) with its DDS source
  /// timestamp; appends the derived messages it causes to `out`. Returns false only for a
  /// BodyState that the rate thins out (kudaku-bridge then leaves out the native sample too),
  /// true for everything else, including samples dropped as malformed.
  bool on_sample(std::string_view topic, std::span<const std::uint8_t> cdr,
                 std::int64_t source_time_ns, std::vector<DerivedMessage>& out);

  /// Whether messages of `channel` are wanted (all are, at first). An unwanted channel's
  /// messages are not built; the state they depend on is still kept, so the channel is right
  /// from its next message when it is wanted again (kudaku-bridge: nobody subscribed).
  void set_wanted(SceneChannel channel, bool wanted) noexcept {
    wanted_[static_cast<std::size_t>(channel)] = wanted;
  }

  const SceneStats& stats() const noexcept { return stats_; }
  const SceneOptions& options() const noexcept { return options_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  bool wanted(SceneChannel c) const noexcept { return wanted_[static_cast<std::size_t>(c)]; }
  SceneOptions options_;
  SceneStats stats_;
  std::array<bool, kSceneChannelCount> wanted_{true, true, true};
};

}  // namespace kudaku::foxglove
