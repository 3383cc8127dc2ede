#pragma once
// The closed loop, one control period at a time. Shared by `qcar simulate`
// (in-process) and the DDS plant process, so that a lockstep DDS run and an
// in-process run make the very same calls and agree bit for bit.
//
// Period k, t_k = k h, h = 1 / control_rate:
//   1. the plant's sensors at t_k become Measurement k      (to_measurement)
//   2. the controller answers Command k = law.update(Measurement k)
//   3. the plant advances to t_{k+1} with
//        xr(t): cubic Hermite through road samples k and k+1 (road_interval)
//        ua(t): Command k held (zero-order hold, convention 9) (command_interval)

#include <cstdint>
#include <vector>

#include "qcar/controller/law.h"
#include "qcar/plant/input.h"
#include "qcar/plant/rig.h"
#include "qcar/road/road.h"

namespace qcar::sim {

controller::Measurement to_measurement(const plant::Sensors& s, std::uint64_t seq);

plant::Hermite road_interval(const road::RoadSample& a, const road::RoadSample& b);

plant::Hermite command_interval(double t0, double t1, double ua);

/// One logged sample of a closed-loop run (at t_k, before advancing).
struct LoopSample {
  plant::State state;      ///< ground truth
  plant::Sensors sensors;  ///< what the controller saw
  double ua = 0;           ///< command k (as sent, before the plant's limit)
};

}  // namespace qcar::sim
