// The figures of `qcar compare-laws` (see compare_laws.h).
#include "qcar/sim/compare_laws.h"

#include <algorithm>
#include <cmath>

#include "qcar/sim/closed_loop.h"
#include "qcar/sim/iso2631.h"

namespace qcar::sim {

namespace {
double rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return v.empty() ? 0.0 : std::sqrt(s / static_cast<double>(v.size()));
}
double max_abs(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m = std::max(m, std::abs(x));
  return m;
}
}  // namespace

std::vector<LawFigures> compare_laws(const CompareSpec& spec) {
  std::vector<LawFigures> out;
  const auto& p = spec.params;
  const double static_load =
      (p.passive.body_mass + p.passive.wheel_mass + (p.model.add_tyre_mass ? p.passive.tyre_mass : 0.0)) * 9.81;
  for (const auto& law : spec.laws) {
    ClosedLoopScenario sc;
    sc.params = p;
    sc.mode = spec.mode;
    sc.road = spec.road;
    sc.controller = law;
    sc.duration = spec.duration;
    const ClosedLoopResult r = run_closed_loop(sc);
    std::vector<double> ab, su, ft, ua;
    for (const auto& s : r.samples) {
      ab.push_back(s.state.ab);
      su.push_back(s.state.xw - s.state.xb);
      ft.push_back(p.passive.tyre_stiffness * (s.state.xr - s.state.xw));
      ua.push_back(s.ua);
    }
    LawFigures f;
    f.spec = law;
    f.name = r.controller;
    f.samples = r.samples.size();
    f.ab_rms = rms(ab);
    f.wk = r.control_rate >= 400;
    if (f.wk) {
      const WeightedFigures w = wk_figures(ab, r.control_rate);
      f.aw_rms = w.aw_rms;
      f.aw_crest = w.crest;
      f.vdv = w.vdv;
    }
    f.susp_max = max_abs(su);
    f.susp_rms = rms(su);
    f.tyre_load_max = max_abs(ft);
    f.tyre_load_rms = rms(ft);
    f.tyre_load_ratio = f.tyre_load_rms / static_load;
    f.ua_max = max_abs(ua);
    out.push_back(f);
  }
  return out;
}

}  // namespace qcar::sim
