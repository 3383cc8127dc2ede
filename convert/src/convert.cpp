// The conversion layer (convert.h).
#include "qcar/convert/convert.h"

#include <cmath>

namespace qcar::convert {

msg::Measurement to_measurement(std::uint64_t rig, const loop::Sample& s) {
  msg::Measurement m;
  m.rig(rig);
  m.seq(s.seq);
#define QCAR_SET(f) m.f(s.f);
  QCAR_SAMPLE_FIELDS(QCAR_SET)
#undef QCAR_SET
  return m;
}

loop::Sample from_measurement(const msg::Measurement& m) {
  loop::Sample s;
  s.seq = m.seq();
#define QCAR_GET(f) s.f = m.f();
  QCAR_SAMPLE_FIELDS(QCAR_GET)
#undef QCAR_GET
  return s;
}

bridge::MeasurementFrame to_frame(const loop::Sample& s, std::uint64_t rig, std::uint32_t flags,
                                  std::int64_t rig_time_ns) {
  bridge::MeasurementFrame f;
  f.seq = s.seq;
  f.rig_time_ns = rig_time_ns;
  f.flags = flags;
  f.rig = rig;
#define QCAR_COPY(x) f.x = s.x;
  QCAR_SAMPLE_FIELDS(QCAR_COPY)
#undef QCAR_COPY
  return f;
}

loop::Sample from_frame(const bridge::MeasurementFrame& f) {
  loop::Sample s;
  s.seq = f.seq;
#define QCAR_COPY(x) s.x = f.x;
  QCAR_SAMPLE_FIELDS(QCAR_COPY)
#undef QCAR_COPY
  return s;
}

bridge::CommandFrame to_command_frame(std::uint64_t k, std::uint64_t rig, std::int64_t rig_time_ns,
                                      const loop::Decision& d, const road::RoadSample& r1) {
  bridge::CommandFrame c;
  c.seq = k;
  c.rig_time_ns = rig_time_ns;
  c.rig = rig;
  c.ua = d.ua;
  c.controller = d.controller;
  c.road_valid = true;
  c.road_t = r1.t;
  c.road_xr = r1.xr;
  c.road_vr = r1.vr;
  return c;
}

loop::Answer answer_of(const bridge::CommandFrame& c, std::int64_t strength) {
  loop::Answer a;
  a.seq = c.seq;
  a.ua = c.ua;
  a.controller = kLinkController;  // the rig's one controller: the PC behind the link
  a.strength = strength;
  return a;
}

std::optional<road::RoadSample> road_of(const bridge::CommandFrame& c, double t_k, double h) {
  if (!c.road_valid || std::abs(c.road_t - (t_k + h)) >= 0.5 * h) return std::nullopt;
  return road::RoadSample{c.seq + 1, c.road_t, c.road_xr, c.road_vr};
}

msg::PlantState to_state(std::uint64_t rig, const loop::PeriodRecord& r) {
  msg::PlantState p;
  p.rig(rig);
  p.seq(r.k);
  if (r.has_truth) {
    const plant::State& x = r.truth;
#define QCAR_SET(f) p.f(x.f);
    QCAR_SET(t) QCAR_SET(xb) QCAR_SET(vb) QCAR_SET(xw) QCAR_SET(vw) QCAR_SET(xr) QCAR_SET(xs) QCAR_SET(p1)
    QCAR_SET(p2) QCAR_SET(fhyd) QCAR_SET(fsusp) QCAR_SET(ffric) QCAR_SET(ab) QCAR_SET(aw) QCAR_SET(ua)
#undef QCAR_SET
    p.stuck(x.stuck ? 1 : 0);
  } else {
    // A real rig: what its transducers say, and the command sent.
    const loop::Sample& s = r.sensors;
#define QCAR_SET(f) p.f(s.f);
    QCAR_SET(t) QCAR_SET(xb) QCAR_SET(vb) QCAR_SET(xw) QCAR_SET(vw) QCAR_SET(xr) QCAR_SET(xs) QCAR_SET(p1)
    QCAR_SET(p2) QCAR_SET(fhyd) QCAR_SET(ab)
#undef QCAR_SET
    p.ua(r.decision.ua);
  }
  p.cmd_seq(r.decision.cmd_seq);
  p.controller(r.decision.controller);
  return p;
}

nlohmann::json to_json(const bridge::LinkCounters& n) {
  return {{"received", n.received},   {"accepted", n.accepted},   {"crc_failed", n.crc_failed},
          {"malformed", n.malformed}, {"duplicate", n.duplicate}, {"out_of_order", n.out_of_order},
          {"stale", n.stale},         {"future", n.future},       {"wrong_rig", n.wrong_rig},
          {"hellos", n.hellos},       {"send_failed", n.send_failed}, {"rejected", n.rejected()}};
}

}  // namespace qcar::convert
