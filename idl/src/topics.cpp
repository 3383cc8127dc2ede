// The topic registry (topics.h).
#include "qcar/idl/topics.h"

#include <stdexcept>

namespace qcar::idl {

const std::vector<TopicInfo>& topics() {
  static const std::vector<TopicInfo> t = {
      // The replay publishes every topic, the recorder reads every topic, and
      // `qcar latency` runs the plant's and the controller's side in one process.
      {TopicId::Road, topic::road, "qcar::msg::RoadSample", "road", nullptr, "qcar-road", "road replay latency",
       "plant recorder latency"},
      {TopicId::Measurement, topic::measurement, "qcar::msg::Measurement", "measurement", nullptr, "qcar-plant",
       "plant replay latency", "controller recorder latency"},
      {TopicId::Command, topic::command, "qcar::msg::ActuatorCommand", "command", nullptr, "qcar-controller",
       "controller replay latency", "plant recorder latency"},
      {TopicId::State, topic::state, "qcar::msg::PlantState", "state", nullptr, "qcar-plant", "plant replay latency",
       "recorder latency"},
      // The plant reads qcar/status to name a dead controller; the controller
      // and the road read it to end when the plant says FINISHED.
      {TopicId::Status, topic::status, "qcar::msg::Status", nullptr, "qcar.status", "every process",
       "plant controller road recorder replay latency", "plant controller road recorder latency"},
      {TopicId::Progress, topic::progress, "qcar::msg::Progress", nullptr, "qcar.progress", "qcar-plant",
       "plant replay latency", "road recorder latency"},
  };
  return t;
}

bool role_in(const char* roles, std::string_view role) {
  std::string_view r(roles);
  while (!r.empty()) {
    const auto sp = r.find(' ');
    if (r.substr(0, sp) == role) return true;
    if (sp == std::string_view::npos) break;
    r.remove_prefix(sp + 1);
  }
  return false;
}

const TopicInfo* find_topic(std::string_view name) {
  for (const auto& t : topics())
    if (name == t.name) return &t;
  return nullptr;
}

const TopicInfo* find_topic_by_type(std::string_view type) {
  for (const auto& t : topics())
    if (type == t.type) return &t;
  return nullptr;
}

std::vector<std::string> topic_names() {
  std::vector<std::string> v;
  for (const auto& t : topics()) v.emplace_back(t.name);
  return v;
}

std::string topic_list() {
  std::string s;
  for (const auto& t : topics()) s += (s.empty() ? "" : ", ") + std::string(t.name);
  return s;
}

const TopicInfo& topic_info(std::string_view name) {
  if (const auto* t = find_topic(name)) return *t;
  throw std::invalid_argument("unknown topic '" + std::string(name) + "' (known: " + topic_list() + ")");
}

const TopicInfo& topic_info(TopicId id) {
  for (const auto& t : topics())
    if (t.id == id) return t;
  throw std::logic_error("topic id missing from the registry");
}

std::string topic_profile(const TopicInfo& t, const std::string& set, bool writer, Transport transport) {
  if (t.key) return endpoint_profile(set, t.key, writer, transport);
  return std::string(t.fixed) + (writer ? ".w" : ".r");
}

std::string topic_profile(const TopicInfo& t, Timing timing, bool writer, Transport transport) {
  return topic_profile(t, profile_set(timing), writer, transport);
}

}  // namespace qcar::idl
