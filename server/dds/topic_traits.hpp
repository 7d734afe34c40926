// What the templates need to know about each generated type: topic name, descriptor, preset.
#pragma once

#include "dds/qos.hpp"

#include "kudaku.h"

#include <concepts>
#include <string_view>

namespace kudaku::dds {

/// Specialised below for every topic type of idl/kudaku.idl, and nowhere else.
template <typename T>
struct TopicTraits;

/// A generated C type that has a TopicTraits specialisation.
template <typename T>
concept TopicType = requires {
  { TopicTraits<T>::name } -> std::convertible_to<const char*>;
  { TopicTraits<T>::descriptor } -> std::convertible_to<const dds_topic_descriptor_t*>;
  { TopicTraits<T>::preset } -> std::convertible_to<QosPreset>;
};

template <>
struct TopicTraits<kudaku_ToolCommand> {
  static constexpr const char* name = kudaku_TOPIC_TOOL_COMMAND;
  static constexpr const dds_topic_descriptor_t* descriptor = &kudaku_ToolCommand_desc;
  static constexpr QosPreset preset = QosPreset::kCommand;
};

template <>
struct TopicTraits<kudaku_ToolFeedback> {
  static constexpr const char* name = kudaku_TOPIC_TOOL_FEEDBACK;
  static constexpr const dds_topic_descriptor_t* descriptor = &kudaku_ToolFeedback_desc;
  static constexpr QosPreset preset = QosPreset::kFeedback;
};

template <>
struct TopicTraits<kudaku_BodyTopology> {
  static constexpr const char* name = kudaku_TOPIC_BODY_TOPOLOGY;
  static constexpr const dds_topic_descriptor_t* descriptor = &kudaku_BodyTopology_desc;
  static constexpr QosPreset preset = QosPreset::kTopology;
};

template <>
struct TopicTraits<kudaku_BodyState> {
  static constexpr const char* name = kudaku_TOPIC_BODY_STATE;
  static constexpr const dds_topic_descriptor_t* descriptor = &kudaku_BodyState_desc;
  static constexpr QosPreset preset = QosPreset::kStream;
};

template <>
struct TopicTraits<kudaku_SimStatus> {
  static constexpr const char* name = kudaku_TOPIC_SIM_STATUS;
  static constexpr const dds_topic_descriptor_t* descriptor = &kudaku_SimStatus_desc;
  static constexpr QosPreset preset = QosPreset::kStream;
};

template <>
struct TopicTraits<kudaku_SimProfile> {
  static constexpr const char* name = kudaku_TOPIC_SIM_PROFILE;
  static constexpr const dds_topic_descriptor_t* descriptor = &kudaku_SimProfile_desc;
  static constexpr QosPreset preset = QosPreset::kStream;
};

template <>
struct TopicTraits<kudaku_SimControlRequest> {
  static constexpr const char* name = kudaku_TOPIC_SIM_CONTROL_REQUEST;
  static constexpr const dds_topic_descriptor_t* descriptor = &kudaku_SimControlRequest_desc;
  static constexpr QosPreset preset = QosPreset::kControl;
};

template <>
struct TopicTraits<kudaku_SimControlReply> {
  static constexpr const char* name = kudaku_TOPIC_SIM_CONTROL_REPLY;
  static constexpr const dds_topic_descriptor_t* descriptor = &kudaku_SimControlReply_desc;
  static constexpr QosPreset preset = QosPreset::kControl;
};

template <>
struct TopicTraits<kudaku_SceneInfo> {
  static constexpr const char* name = kudaku_TOPIC_SCENE_INFO;
  static constexpr const dds_topic_descriptor_t* descriptor = &kudaku_SceneInfo_desc;
  static constexpr QosPreset preset = QosPreset::kTopology;
};

template <>
struct TopicTraits<kudaku_ToolInput> {
  static constexpr const char* name = kudaku_TOPIC_TOOL_INPUT;
  static constexpr const dds_topic_descriptor_t* descriptor = &kudaku_ToolInput_desc;
  static constexpr QosPreset preset = QosPreset::kInput;
};

template <>
struct TopicTraits<kudaku_LoopStats> {
  static constexpr const char* name = kudaku_TOPIC_LOOP_STATS;
  static constexpr const dds_topic_descriptor_t* descriptor = &kudaku_LoopStats_desc;
  static constexpr QosPreset preset = QosPreset::kStream;
};

template <>
struct TopicTraits<kudaku_WorldSnapshot> {
  static constexpr const char* name = kudaku_TOPIC_WORLD_SNAPSHOT;
  static constexpr const dds_topic_descriptor_t* descriptor = &kudaku_WorldSnapshot_desc;
  static constexpr QosPreset preset = QosPreset::kSnapshot;
};

template <>
struct TopicTraits<kudaku_BodySurface> {
  static constexpr const char* name = kudaku_TOPIC_BODY_SURFACE;
  static constexpr const dds_topic_descriptor_t* descriptor = &kudaku_BodySurface_desc;
  static constexpr QosPreset preset = QosPreset::kSurface;
};
static_assert(kSurfaceDepth == static_cast<int32_t>(kudaku_SURFACE_HISTORY_DEPTH) &&
              kudaku_SURFACE_FULL_EVERY < kudaku_SURFACE_HISTORY_DEPTH);

/// One topic of the contract, for programs that handle every topic alike (recorder, replay).
struct TopicSpec {
  const char* name;
  const dds_topic_descriptor_t* descriptor;
  QosPreset preset;
};

template <TopicType T>
constexpr TopicSpec topic_spec() {
  return {TopicTraits<T>::name, TopicTraits<T>::descriptor, TopicTraits<T>::preset};
}

/// Every topic of idl/kudaku.idl, in the order of the file.
inline constexpr TopicSpec kAllTopics[] = {
    topic_spec<kudaku_ToolCommand>(),       topic_spec<kudaku_ToolFeedback>(),
    topic_spec<kudaku_BodyTopology>(),      topic_spec<kudaku_BodyState>(),
    topic_spec<kudaku_SimStatus>(),         topic_spec<kudaku_SimProfile>(),
    topic_spec<kudaku_SimControlRequest>(), topic_spec<kudaku_SimControlReply>(),
    topic_spec<kudaku_SceneInfo>(),         topic_spec<kudaku_ToolInput>(),
    topic_spec<kudaku_LoopStats>(),         topic_spec<kudaku_WorldSnapshot>(),
    topic_spec<kudaku_BodySurface>()};

/// The spec of topic `name`, or nullptr when it is not one of kudaku's.
inline const TopicSpec* find_topic_spec(std::string_view name) noexcept {
  for (const TopicSpec& s : kAllTopics)
    if (name == s.name) return &s;
  return nullptr;
}

}  // namespace kudaku::dds
