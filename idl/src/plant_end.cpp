// When the run's plant has ended (plant_end.h).
#include "qcar/idl/plant_end.h"

#include <map>
#include <mutex>
#include <sstream>

#include <fastdds/rtps/common/InstanceHandle.h>

namespace qcar::idl {

namespace {
struct Gone {
  bool lease_expired = false;
  std::chrono::steady_clock::time_point at;
};
std::mutex g_mu;
std::map<std::string, Gone> g_gone;  // by participant GUID prefix
}  // namespace

void note_participant_gone(const std::string& guid_prefix, bool lease_expired) {
  std::lock_guard<std::mutex> lock(g_mu);
  g_gone[guid_prefix] = Gone{lease_expired, std::chrono::steady_clock::now()};
}

void note_participant_back(const std::string& guid_prefix) {
  std::lock_guard<std::mutex> lock(g_mu);
  g_gone.erase(guid_prefix);
}

std::string writer_participant(const eprosima::fastdds::dds::SampleInfo& info) {
  const auto guid = eprosima::fastrtps::rtps::iHandle2GUID(info.publication_handle);
  std::ostringstream s;
  s << guid.guidPrefix;
  return s.str();
}

std::string participant_gone(const std::string& guid_prefix, std::chrono::milliseconds grace) {
  std::lock_guard<std::mutex> lock(g_mu);
  const auto it = g_gone.find(guid_prefix);
  if (it == g_gone.end()) return {};
  if (!it->second.lease_expired) return "left";
  return std::chrono::steady_clock::now() - it->second.at >= grace ? "lease expired" : "";
}

void PlantEnd::see(const msg::Status& s, const eprosima::fastdds::dds::SampleInfo& info) {
  if (std::string(s.role()) != "plant") return;
  const std::string name(s.name());
  // Only a plant whose run began (past period 0) can end it: one that went
  // before (stopped while it waited, or restarting: qcar::security restarts a
  // plant that has not decided period 0) is a plant still to come.
  const bool ended = s.state() == msg::ProcessState::FINISHED || s.state() == msg::ProcessState::FAILED;
  if (!ended && !(s.state() == msg::ProcessState::RUNNING && s.seq() > 0)) return;
  plants_[writer_participant(info)] = name;
  if (!why_ && (s.state() == msg::ProcessState::FINISHED || s.state() == msg::ProcessState::FAILED))
    why_ = "the plant '" + name + "' said " + (s.state() == msg::ProcessState::FINISHED ? "FINISHED" : "FAILED");
}

std::optional<std::string> PlantEnd::ended() {
  if (why_) return why_;
  for (const auto& [prefix, name] : plants_)
    if (const std::string how = participant_gone(prefix, grace_); !how.empty()) {
      why_ = "the participant of plant '" + name + "' " + (how == "left" ? "left" : "is gone (its lease expired)");
      break;
    }
  return why_;
}

}  // namespace qcar::idl
