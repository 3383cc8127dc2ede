#pragma once
// In-process closed-loop run: rig + road + control law, sampled at the
// control period with the command held between periods - the period state
// machine of qcar::loop with the simulated rig and the law in-process. This
// is what `qcar simulate` runs, and what a lockstep DDS run must equal.

#include <string>
#include <vector>

#include "qcar/config/params.h"
#include "qcar/plant/rig.h"
#include "qcar/recorder/measured_csv.h"
#include "qcar/road/road.h"
#include "qcar/loop/signals.h"

namespace qcar::sim {

using LoopSample = loop::LoopSample;

struct ClosedLoopScenario {
  config::Params params;
  plant::Mode mode = plant::Mode::Active;
  road::RoadSpec road;
  std::string controller = "pa";  ///< "pa" | "passive"
  double duration = 0;            ///< [s]; <= 0: the road's natural duration
};

struct ClosedLoopResult {
  std::vector<LoopSample> samples;  ///< k = 0..K at t_k = k / control_rate
  std::string controller;
  plant::Mode mode = plant::Mode::Active;
  double control_rate = 0;
  plant::IntegratorStats stats;
};

ClosedLoopResult run_closed_loop(const ClosedLoopScenario& scenario);

/// Peaks and RMS of the response variables the paper compares (Table III,
/// section 9). Suspension displacement is Xw - Xb, tyre deflection Xr - Xw.
struct ResponseMetrics {
  double ab_max = 0, ab_min = 0, ab_rms = 0;          ///< body acceleration [m/s^2]
  double susp_max = 0, susp_min = 0, susp_rms = 0;    ///< Xw - Xb [m]
  double tyre_max = 0, tyre_min = 0, tyre_rms = 0;    ///< Xr - Xw [m]
  double ua_max = 0, ua_min = 0;                      ///< command [V]
  double fhyd_max = 0, fhyd_min = 0;                  ///< actuator force [N]
  double duration = 0;                                ///< [s]
};

ResponseMetrics metrics(const ClosedLoopResult& r);

/// The run's signals in the measured-data format (ground-truth-free: the
/// sensors' view), input_hold = zoh since ua is a held command.
recorder::MeasuredData to_measured(const ClosedLoopResult& r, const std::string& source);

}  // namespace qcar::sim
