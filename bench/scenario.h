#pragma once
// The benchmark scenario, shared by plant_bench and bench_accuracy_test so
// the speed figures and the accuracy claim are about the same run:
// the rig driven by a road sampled at 1 kHz (cubic Hermite through the
// samples' values and slopes), advanced one 1 ms period at a time by the
// loop library's period state machine, with an optional control law whose
// command is held over each period (ZOH); without a law the valve stays at null.

#include <vector>

#include "qcar/controller/law.h"
#include "qcar/loop/loop.h"
#include "qcar/plant/rig.h"
#include "qcar/road/road.h"

namespace qcar::bench {

/// All samples of a road source over its duration (taken before timing).
inline std::vector<road::RoadSample> sample_road(road::RoadSource& src) {
  const std::size_t n = static_cast<std::size_t>(src.duration() * src.rate() + 0.5) + 1;
  std::vector<road::RoadSample> out;
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) out.push_back(src.next());
  return out;
}

/// Runs the rig over the road from rest; `each(rig)` after every period.
template <class Each>
void run(plant::Rig& rig, const std::vector<road::RoadSample>& road, controller::ControlLaw* law,
         Each&& each) {
  loop::Config cfg;
  cfg.period = road.size() > 1 ? road[1].t - road[0].t : 1e-3;
  cfg.periods = road.size() - 1;
  loop::SimRig backend(rig);
  loop::LawPort port([law](const loop::Sample& m) { return law ? law->update(m).ua : 0.0; });
  loop::SampledRoad feed(road);
  // The last period is logged, not advanced: `each` sees every advance.
  loop::Loop lp(cfg, backend, port, feed, [&](const loop::PeriodRecord& r) {
    if (r.k < cfg.periods) each(static_cast<const plant::Rig&>(rig));
  });
  loop::run_plain(lp);
}

inline void run(plant::Rig& rig, const std::vector<road::RoadSample>& road, controller::ControlLaw* law) {
  run(rig, road, law, [](const plant::Rig&) {});
}

}  // namespace qcar::bench
