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

  loop::Config cfg;
  cfg.timing = loop::Timing::Lockstep;
  cfg.period = 1.0 / rate;
  cfg.periods = periods;
  loop::SimRig backend(rig);
  loop::LawPort port([&](const loop::Sample& m) { return law->update(m).ua; });
  loop::GeneratedRoad feed(*road);
  loop::Loop lp(cfg, backend, port, feed, [&](const loop::PeriodRecord& r) { out.samples.push_back(loop::to_sample(r)); });
  loop::run_plain(lp);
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
  return loop::to_measured(r.samples, r.mode, r.control_rate, r.controller, source);
}

}  // namespace qcar::sim
