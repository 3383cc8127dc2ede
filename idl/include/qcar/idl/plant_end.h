#pragma once
// When the run's plant has ended, for the processes that serve it (road,
// controllers, recorder): they end with the run however they were started,
// not only under `qcar run` (docs/dds.md, "How a run ends").
//
// Two paths, so that a lost last sample is never a reason to wait forever:
//   1. the plant's status says FINISHED or FAILED: a reliable, transient-local
//      sample the plant waits (bounded) to be acknowledged before its
//      participant goes, so it is repaired like any reliable sample;
//   2. the plant's participant is gone: removed (it left; its last
//      announcement says so) or dropped (its lease expired: killed, stalled,
//      or a network that lost it) and not back within kLeaseGrace - after its
//      status had been seen, so a plant that has not come yet is not mistaken
//      for one that went (its status must have said RUNNING past period 0: a
//      plant that went before is one still to come).
//      The grace is each process's --dead-after (0.5 s): a link down for
//      less is ridden out (the lease, 250 ms, expires, the link comes back,
//      the plant is discovered again); a killed plant ends the others about
//      0.9 s after its death. A lab that rides out longer outages sets it
//      longer, as it sets the plant's own --dead-after (1 s).
#include <chrono>
#include <map>
#include <optional>
#include <string>

#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include "qcar.h"

namespace qcar::idl {

/// Remote participants this process saw go, by GUID prefix (a participant's
/// identity: a restarted process has a new one, so its old incarnation's
/// lease expiring is not the new one gone): recorded by every Participant's
/// listener (DiscoveryLog), cleared when one is discovered again.
/// Thread-safe (Fast DDS's discovery threads write it).
void note_participant_gone(const std::string& guid_prefix, bool lease_expired);
void note_participant_back(const std::string& guid_prefix);
/// "left" if the participant left, "lease expired" if it was dropped at
/// least `grace` ago and not discovered again; empty otherwise.
std::string participant_gone(const std::string& guid_prefix, std::chrono::milliseconds grace);
/// The GUID prefix (text) of the participant that wrote a sample.
std::string writer_participant(const eprosima::fastdds::dds::SampleInfo& info);

class PlantEnd {
 public:
  /// `lease_grace`: how long a plant dropped on its lease may take to come
  /// back before its run counts as over.
  explicit PlantEnd(std::chrono::milliseconds lease_grace = std::chrono::milliseconds(500)) : grace_(lease_grace) {}
  /// Feeds one status sample of any process (only a plant's count), with its SampleInfo.
  void see(const msg::Status& s, const eprosima::fastdds::dds::SampleInfo& info);
  /// Why the plant's run is over (e.g. "the plant 'plant' said FINISHED",
  /// "the participant of plant 'plant' left"); nullopt while it is not.
  std::optional<std::string> ended();

 private:
  std::chrono::milliseconds grace_;
  std::map<std::string, std::string> plants_;  ///< GUID prefix -> name of each plant whose run was seen
  std::optional<std::string> why_;
};

}  // namespace qcar::idl
