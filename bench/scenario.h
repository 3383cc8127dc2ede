#pragma once
// The benchmark scenario, shared by plant_bench and bench_accuracy_test so
// the speed figures and the accuracy claim are about the same run:
// the rig driven by a road sampled at 1 kHz (cubic Hermite through the
// samples' values and slopes), advanced one 1 ms period at a time, with an
// optional control law whose command is held over each period (ZOH).

#include <vector>

#include "qcar/controller/law.h"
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
  rig.reset(road.front().t, road.front().xr);
  for (std::size_t k = 0; k + 1 < road.size(); ++k) {
    const auto& a = road[k];
    const auto& b = road[k + 1];
    double ua = 0.0;
    if (law) {
      const auto s = rig.sensors();
      controller::Measurement m;
      m.seq = a.index;
      m.t = s.t;
      m.vb = s.vb;
      m.vw = s.vw;
      m.fhyd = s.fhyd;
      m.xb = s.xb;
      m.xw = s.xw;
      m.xr = s.xr;
      ua = law->update(m).ua;
    }
    rig.advance(plant::Hermite{a.t, b.t, a.xr, b.xr, a.vr, b.vr}, plant::Hermite::hold(a.t, b.t, ua));
    each(rig);
  }
}

inline void run(plant::Rig& rig, const std::vector<road::RoadSample>& road, controller::ControlLaw* law) {
  run(rig, road, law, [](const plant::Rig&) {});
}

}  // namespace qcar::bench
