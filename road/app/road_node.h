#pragma once
// qcar-road's DDS adapter: a road source (qcar::road) as a DDS participant.
//
// Publishes road samples k = 0, 1, ... on qcar/road (reliable) a window
// ahead of the plant: it follows the plant's progress on qcar/progress
// (written by the plant every few periods) and keeps samples up to
// (progress + window) published, so the plant always has sample k+1 when it
// advances from t_k, and the road never floods a reader's history. If the
// plant shows no progress for a while (a discovery race at start, or a
// plant that writes no progress, such as a hardware bridge), the road takes
// the period from the plant's status (10 Hz), or sends the unconsumed window
// again; the plant drops duplicates by seq.
#include <cstdint>
#include <memory>
#include <string>

#include "qcar/config/params.h"
#include "qcar/idl/dds.h"
#include "qcar/road/road.h"

namespace qcar::road_app {

struct RoadOptions {
  config::Params params;
  road::RoadSpec spec;
  int domain = 0;
  std::uint64_t rig = 0;
  idl::Timing timing = idl::Timing::Lockstep;
  idl::Transport transport = idl::Transport::Shm;
  std::uint64_t window = 60;  ///< samples ahead of the plant's progress (< the road profiles' history depth, 64)
  std::string name = "road";
  /// End when the plant's run is over: its status says FINISHED or FAILED,
  /// or its participant is gone (qcar/idl/plant_end.h). false: --stay.
  bool exit_when_plant_finishes = true;
  double dead_after = 0.5;  ///< [s] a plant dropped on its lease may take to come back
  bool quiet = false;
};

class RoadNode {
 public:
  explicit RoadNode(RoadOptions options);
  ~RoadNode();
  /// Runs until a stop request or the plant's run is over; returns samples published.
  std::uint64_t run();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace qcar::road_app
