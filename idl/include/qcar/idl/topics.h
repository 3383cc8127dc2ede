#pragma once
// The one topic registry: every qcar data topic with its DDS type and its
// QoS profile in each timing set (docs/dds.md). qcar-recorder, qcar-replay,
// `qcar run`'s scenario check ([record].topics) and every node take topic
// names, types and profile names from here, so a new topic is one line.
//
//   auto w = idl::open_writer<idl::TopicId::Road>(part, timing);   // name, type and profile from here
//   auto r = idl::open_reader<idl::TopicId::Status>(part, timing);
//   const auto& t = idl::topic_info("qcar/road");             // throws std::invalid_argument naming the known ones
//   idl::visit_topic_type(t, [&]<class T, class PS>() { ... });  // the generated type of a topic
//
// Profiles: a per-set topic has "<set>.<key>.<w|r>[.ds]" (set = lockstep |
// realtime | realtime_reliable; ".ds" with the datasharing transport); a
// fixed topic (status, progress) has "<fixed>.<w|r>" in every set.
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "qcar/idl/dds.h"

namespace qcar::idl {

enum class TopicId { Road, Measurement, Command, State, Status, Progress };

struct TopicInfo {
  TopicId id;
  const char* name;   ///< "qcar/road"
  const char* type;   ///< the generated type's name: "qcar::msg::RoadSample"
  const char* key;    ///< profile key in each timing set ("road"), or nullptr for a fixed profile
  const char* fixed;  ///< the fixed profile's prefix ("qcar.status"), or nullptr
  const char* writer; ///< which process writes it (docs)
  /// The DDS Security roles that may publish / subscribe it (space-separated;
  /// the keystore's permissions are generated from these).
  const char* publishers;
  const char* subscribers;
};

/// Whether `role` is one of the space-separated `roles`.
bool role_in(const char* roles, std::string_view role);

/// Every qcar data topic, in a fixed order (road, measurement, command,
/// state, status, progress). The bench's ping/pong are not data topics.
const std::vector<TopicInfo>& topics();
/// The topic named `name`, or nullptr.
const TopicInfo* find_topic(std::string_view name);
/// The topic whose type is `type` ("qcar::msg::Status"), or nullptr.
const TopicInfo* find_topic_by_type(std::string_view type);
/// The topic named `name`; std::invalid_argument "unknown topic 'x' (known: ...)" otherwise.
const TopicInfo& topic_info(std::string_view name);
/// Every topic name, in registry order.
std::vector<std::string> topic_names();
/// "qcar/road, qcar/measurement, ..." (for messages).
std::string topic_list();

/// The topic's endpoint profile for a timing set: "<set>.<key>.<w|r>[.ds]"
/// or "<fixed>.<w|r>".
std::string topic_profile(const TopicInfo& t, Timing timing, bool writer, Transport transport);
std::string topic_profile(const TopicInfo& t, const std::string& set, bool writer, Transport transport);

/// The topic `id`'s registry entry.
const TopicInfo& topic_info(TopicId id);

/// The generated types of topic `Id` (TopicTypes<Id>::T, ::PS): X(id, type) for each topic.
#define QCAR_TOPIC_TYPES(X) \
  X(Road, RoadSample) X(Measurement, Measurement) X(Command, ActuatorCommand) X(State, PlantState) \
  X(Status, Status) X(Progress, Progress)
template <TopicId Id>
struct TopicTypes;
#define QCAR_TOPIC_TYPE(id, type)                \
  template <>                                    \
  struct TopicTypes<TopicId::id> {               \
    using T = qcar::msg::type;                   \
    using PS = qcar::msg::type##PubSubType;      \
  };
QCAR_TOPIC_TYPES(QCAR_TOPIC_TYPE)
#undef QCAR_TOPIC_TYPE

/// The writer of topic `Id` on `p`, with the topic's profile in the timing
/// set (and the transport's variant). `strength`: the ownership strength of
/// an exclusive topic's writer; `time_scale`: see Participant::writer.
template <TopicId Id>
Writer<typename TopicTypes<Id>::T> open_writer(Participant& p, Timing timing,
                                               std::optional<std::uint32_t> strength = {},
                                               std::optional<double> time_scale = {}) {
  const TopicInfo& t = topic_info(Id);
  return p.writer<typename TopicTypes<Id>::T, typename TopicTypes<Id>::PS>(
      t.name, topic_profile(t, timing, true, p.transport()), strength, time_scale);
}

/// The reader of topic `Id` on `p`, with the topic's profile in the timing set.
template <TopicId Id>
Reader<typename TopicTypes<Id>::T> open_reader(Participant& p, Timing timing, std::optional<double> time_scale = {}) {
  const TopicInfo& t = topic_info(Id);
  return p.reader<typename TopicTypes<Id>::T, typename TopicTypes<Id>::PS>(
      t.name, topic_profile(t, timing, false, p.transport()), time_scale);
}

/// Calls f.template operator()<T, PubSubType>() with the topic's generated
/// types (a C++20 templated lambda: [&]<class T, class PS>() { ... }).
template <class F>
decltype(auto) visit_topic_type(const TopicInfo& t, F&& f) {
  switch (t.id) {
#define QCAR_VISIT(id, type)  \
  case TopicId::id:           \
    return f.template operator()<TopicTypes<TopicId::id>::T, TopicTypes<TopicId::id>::PS>();
    QCAR_TOPIC_TYPES(QCAR_VISIT)
#undef QCAR_VISIT
  }
  throw std::logic_error("visit_topic_type: a topic id without types");
}

}  // namespace qcar::idl
