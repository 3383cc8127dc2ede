// In-process closed loop: the reference a lockstep DDS run is checked against.
#include "qcar/sim/closed_loop.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "qcar/controller/law.h"

namespace qcar::sim {

ClosedLoopResult run_closed_loop(const ClosedLoopScenario& sc) {
  const double rate = sc.params.simulation.control_rate;
  auto road = road::make_road(sc.road, sc.params, rate);
  const double duration = sc.duration > 0 ? sc.duration : road->duration();
  const auto periods = static_cast<std::uint64_t>(std::llround(duration * rate));
  if (periods < 1) throw std::invalid_argument(fmt::format("run_closed_loop(): duration {} s is shorter than one control period", duration));

  auto law = controller::make_law(sc.controller, sc.params);
  plant::Rig rig(sc.params, sc.mode);

  ClosedLoopResult out;
  out.controller = law->name();
  out.mode = sc.mode;
  out.control_rate = rate;
  out.samples.reserve(periods + 1);

  road::RoadSample r0 = road->next();
  rig.reset(r0.t, r0.xr);
  for (std::uint64_t k = 0;; ++k) {
    const plant::Sensors s = rig.sensors();
    const controller::Command c = law->update(to_measurement(s, k));
    out.samples.push_back({rig.state(), s, c.ua});
    if (k == periods) break;
    const road::RoadSample r1 = road->next();
    rig.advance(road_interval(r0, r1), command_interval(r0.t, r1.t, c.ua));
    r0 = r1;
  }
  out.stats = rig.stats();
  return out;
}

ResponseMetrics metrics(const ClosedLoopResult& r) {
  ResponseMetrics m;
  if (r.samples.empty()) return m;
  double sab = 0, ssu = 0, sty = 0;
  bool first = true;
  for (const auto& s : r.samples) {
    const double ab = s.state.ab, su = s.state.xw - s.state.xb, ty = s.state.xr - s.state.xw;
    const double ua = r.mode == plant::Mode::Active ? s.state.ua : 0.0;
    if (first) {
      m.ab_max = m.ab_min = ab;
      m.susp_max = m.susp_min = su;
      m.tyre_max = m.tyre_min = ty;
      m.ua_max = m.ua_min = ua;
      m.fhyd_max = m.fhyd_min = s.state.fhyd;
      first = false;
    }
    m.ab_max = std::max(m.ab_max, ab);
    m.ab_min = std::min(m.ab_min, ab);
    m.susp_max = std::max(m.susp_max, su);
    m.susp_min = std::min(m.susp_min, su);
    m.tyre_max = std::max(m.tyre_max, ty);
    m.tyre_min = std::min(m.tyre_min, ty);
    m.ua_max = std::max(m.ua_max, ua);
    m.ua_min = std::min(m.ua_min, ua);
    m.fhyd_max = std::max(m.fhyd_max, s.state.fhyd);
    m.fhyd_min = std::min(m.fhyd_min, s.state.fhyd);
    sab += ab * ab;
    ssu += su * su;
    sty += ty * ty;
  }
  const double n = static_cast<double>(r.samples.size());
  m.ab_rms = std::sqrt(sab / n);
  m.susp_rms = std::sqrt(ssu / n);
  m.tyre_rms = std::sqrt(sty / n);
  m.duration = r.samples.back().state.t - r.samples.front().state.t;
  return m;
}

recorder::MeasuredData to_measured(const ClosedLoopResult& r, const std::string& source) {
  recorder::MeasuredData d;
  const bool active = r.mode == plant::Mode::Active;
  d.metadata["format"] = "qcar-measured/1";
  d.metadata["mode"] = plant::to_string(r.mode);
  d.metadata["sample_rate_hz"] = fmt::format("{:g}", r.control_rate);
  d.metadata["source"] = source;
  d.metadata["input_hold"] = active ? "zoh" : "smooth";
  d.metadata["controller"] = r.controller;
  d.mode = plant::to_string(r.mode);
  d.input_hold = active ? recorder::InputHold::Zoh : recorder::InputHold::Smooth;
  d.columns = {"t", "xr", "xb", "xw", "ab"};
  if (active) d.columns.insert(d.columns.end(), {"ua", "fhyd", "p1", "p2", "xs"});
  for (const auto& c : d.columns) d.data[c].reserve(r.samples.size());
  for (const auto& s : r.samples) {
    const auto& z = s.sensors;
    d.data["t"].push_back(z.t);
    d.data["xr"].push_back(z.xr);
    d.data["xb"].push_back(z.xb);
    d.data["xw"].push_back(z.xw);
    d.data["ab"].push_back(z.ab);
    if (active) {
      d.data["ua"].push_back(s.ua);
      d.data["fhyd"].push_back(z.fhyd);
      d.data["p1"].push_back(z.p1);
      d.data["p2"].push_back(z.p2);
      d.data["xs"].push_back(z.xs);
    }
  }
  return d;
}

}  // namespace qcar::sim
