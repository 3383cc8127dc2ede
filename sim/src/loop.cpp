// The per-period pieces of the closed loop (see loop.h).
#include "qcar/sim/loop.h"

namespace qcar::sim {

controller::Measurement to_measurement(const plant::Sensors& s, std::uint64_t seq) {
  controller::Measurement m;
  m.seq = seq;
  m.t = s.t;
  m.vb = s.vb;
  m.vw = s.vw;
  m.fhyd = s.fhyd;
  m.xb = s.xb;
  m.xw = s.xw;
  m.xr = s.xr;
  return m;
}

plant::Hermite road_interval(const road::RoadSample& a, const road::RoadSample& b) {
  return {a.t, b.t, a.xr, b.xr, a.vr, b.vr};
}

plant::Hermite command_interval(double t0, double t1, double ua) {
  return plant::Hermite::hold(t0, t1, ua);
}

}  // namespace qcar::sim
