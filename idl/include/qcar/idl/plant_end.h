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
//      or a network that lost it) - after its status had been seen, so a
//      plant that has not come yet is not mistaken for one that went.
#include <chrono>
#include <optional>
#include <set>
#include <string>

#include "qcar.h"

namespace qcar::idl {

/// Remote participants this process saw go, by participant name: recorded by
/// every Participant's listener (DiscoveryLog), cleared when one is
/// discovered again. Thread-safe (Fast DDS's discovery threads write it).
void note_participant_gone(const std::string& name, bool lease_expired);
void note_participant_back(const std::string& name);
/// "left" or "lease expired" if the named participant is gone; empty otherwise.
std::string participant_gone(const std::string& name);

class PlantEnd {
 public:
  /// Feeds one status sample of any process (only a plant's count).
  void see(const msg::Status& s);
  /// Why the plant's run is over (e.g. "the plant 'plant' said FINISHED",
  /// "the participant of plant 'plant' left"); nullopt while it is not.
  std::optional<std::string> ended();

 private:
  std::set<std::string> plants_;  ///< names of the plants whose status was seen
  std::optional<std::string> why_;
};

}  // namespace qcar::idl
