#pragma once
// A closed-loop run's signals: what every period logged, and the same in the
// measured-data format (docs/measured-data-format.md) - the sensors' view,
// with input_hold = zoh in active mode since ua is a held command. Shared by
// `qcar simulate` and the rig node, so both write the same file.
#include <string>
#include <vector>

#include "qcar/loop/loop.h"
#include "qcar/recorder/measured_csv.h"

namespace qcar::loop {

/// One logged sample of a closed-loop run (at t_k, before advancing).
struct LoopSample {
  plant::State state;      ///< ground truth (zero where the backend has none)
  plant::Sensors sensors;  ///< what the controller saw
  double ua = 0;           ///< command k (as applied over [t_k, t_k+1], before the rig's limit)
};

inline LoopSample to_sample(const PeriodRecord& r) {
  return {r.has_truth ? r.truth : plant::State{}, r.sensors, r.decision.ua};
}

/// The run's signals in the measured-data format.
recorder::MeasuredData to_measured(const std::vector<LoopSample>& samples, plant::Mode mode, double control_rate,
                                   const std::string& controller, const std::string& source);

}  // namespace qcar::loop
