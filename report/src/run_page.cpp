// The page of one run (see run_page.h).
#include "qcar/report/run_page.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "qcar/report/page.h"
#include "qcar/report/plot.h"

namespace qcar::report {
namespace {

double quantile(std::vector<double> v, double q) {
  std::erase_if(v, [](double x) { return !std::isfinite(x); });
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto i = static_cast<std::size_t>(pos);
  return i + 1 < v.size() ? v[i] + (pos - static_cast<double>(i)) * (v[i + 1] - v[i]) : v[i];
}

std::vector<double> scaled(const std::vector<double>& v, double k) {
  std::vector<double> o(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) o[i] = v[i] * k;
  return o;
}

std::string ctl_name(double id) { return id == 0 ? std::string("fallback (ua = 0)") : fmt::format("controller {:.0f}", id); }

}  // namespace

namespace run_page {

void check(const RunData& r) {
  const std::size_t n = r.t.size();
  if (n == 0) throw std::invalid_argument("run report: no periods");
  auto same_length = [&](const std::vector<double>& v, const std::string& what) {
    if (!v.empty() && v.size() != n)
      throw std::invalid_argument(fmt::format("run report: {} has {} values for {} periods", what, v.size(), n));
  };
  for (const auto* s : {&r.xr, &r.xb, &r.xw, &r.ab, &r.ua, &r.fhyd}) same_length(s->v, s->name);
  same_length(r.controller, "controller");
  same_length(r.fallback, "fallback");
  same_length(r.on_time, "on_time");
  same_length(r.round_trip_ms, "round trip");
}

double period(const RunData& r) {
  const std::size_t n = r.t.size();
  return r.rate > 0 ? 1.0 / r.rate : (n > 1 ? r.t[1] - r.t[0] : 1e-3);
}

void Drivers::decorate(Plot& p) const {
  for (const auto& s : spans) p.span(s);
  for (const auto& m : markers) p.marker(m);
}

Drivers who_drove(const RunData& r, double h) {
  const std::size_t n = r.t.size();
  Drivers d;
  auto& ctl = d.ctl;
  auto& iv = d.intervals;
  auto& spans = d.spans;
  auto& markers = d.markers;
  // Who drove: intervals of equal controller id; fallback = id 0 or the flag.
  ctl.assign(n, NAN);
  for (std::size_t k = 0; k < n; ++k) {
    ctl[k] = r.controller.empty() ? NAN : r.controller[k];
    if (!r.fallback.empty() && r.fallback[k] != 0) ctl[k] = 0;
  }
  if (!r.controller.empty()) {
    for (std::size_t k = 0; k < n; ++k) {
      if (iv.empty() || iv.back().id != ctl[k]) iv.push_back({ctl[k], k, k});
      else iv.back().k1 = k;
    }
  }
  for (std::size_t i = 0; i < iv.size(); ++i) {
    const auto& v = iv[i];
    if (v.id == 0)
      spans.push_back({r.t[v.k0], r.t[v.k1] + h, "fallback", "fallback period (no live controller: ua = 0)", "#f4a582"});
    if (i == 0) continue;
    const double prev = iv[i - 1].id;
    if (v.id == 0)
      markers.push_back({r.t[v.k0], "fallback", fmt::format("fallback from {:.3f} s", r.t[v.k0]), "#b2182b", true});
    else if (prev != 0)
      markers.push_back({r.t[v.k0], "swap", fmt::format("swap: controller {:.0f} -> {:.0f}", prev, v.id), "#1b7837", false});
    else
      markers.push_back(
          {r.t[v.k0], "swap", fmt::format("takeover: controller {:.0f} after fallback", v.id), "#1b7837", false});
  }
  for (const auto& e : r.events)
    markers.push_back({e.t, e.kind, e.label, e.kind == "kill" ? "#b2182b" : "#762a83", true});
  return d;
}

Deadlines count_deadlines(const RunData& r, const Drivers& d, double h) {
  const std::size_t n = r.t.size();
  Deadlines c;
  for (std::size_t k = 0; k < n; ++k) {
    if (!r.on_time.empty() && r.on_time[k] == 0) ++c.late;
    if (d.ctl[k] == 0) ++c.fb;
    if (!r.round_trip_ms.empty() && std::isfinite(r.round_trip_ms[k])) {
      ++c.have_rt;
      if (r.round_trip_ms[k] > 1e3 * h) ++c.over;
    }
  }
  c.med = r.round_trip_ms.empty() ? NAN : quantile(r.round_trip_ms, 0.5);
  c.p99 = r.round_trip_ms.empty() ? NAN : quantile(r.round_trip_ms, 0.99);
  c.mx = r.round_trip_ms.empty() ? NAN : quantile(r.round_trip_ms, 1.0);
  return c;
}

void add_controllers_section(Page& page, const RunData& r, const Drivers& d, const Deadlines& c, double h) {
  const std::size_t n = r.t.size();
  const auto& ctl = d.ctl;
  const auto& iv = d.intervals;
  const auto& markers = d.markers;
  const auto& [late, fb, over, have_rt, med, p99, mx] = c;
  const Axis taxis{"run time t", "s"};
  page.heading("Controllers and deadlines", 2, "controllers");
  std::vector<std::vector<std::string>> rows;
  for (const auto& v : iv)
    rows.push_back({std::isnan(v.id) ? "unknown" : ctl_name(v.id), fmt::format("{:.3f}", r.t[v.k0]),
                    fmt::format("{:.3f}", r.t[v.k1] + h), fmt::format("{}", v.k1 - v.k0 + 1)});
  page.table({"who drove", "from t [s]", "to t [s]", "periods"}, rows, "run-intervals");
  std::vector<std::vector<std::string>> ev;
  for (const auto& m : markers) ev.push_back({m.kind, fmt::format("{:.3f}", m.x), m.label});
  if (!ev.empty()) page.table({"event", "t [s]", "what"}, ev, "run-events");
  page.table({"periods", "commands late or missing (on_time = 0)", "fallback periods", "round trips measured",
              "round trips > 1 period", "median [ms]", "99th percentile [ms]", "max [ms]"},
             {{fmt::format("{}", n), r.on_time.empty() ? "-" : fmt::format("{}", late), fmt::format("{}", fb),
               fmt::format("{}", have_rt), fmt::format("{}", over), fmt::format("{:.3f}", med),
               fmt::format("{:.3f}", p99), fmt::format("{:.3f}", mx)}},
             "run-deadlines");

  if (!r.controller.empty()) {
    Plot p("run-controller", "Which controller drove each period");
    p.x(taxis).y({"controller id (0 = fallback)", "", false, -0.3, std::max(2.0, *std::max_element(ctl.begin(), ctl.end())) + 1.4});  // room for the labels
    p.size(960, 240);
    Series s;
    s.name = "driving controller (0 = fallback)";
    s.kind = Kind::Step;
    s.x = r.t;
    s.y = ctl;
    s.width = 2.2;
    s.color = "#000000";
    p.add(std::move(s));
    d.decorate(p);
    page.figure(p, "The id of the controller whose command the plant applied over [t_k, t_k+1] (0 = the plant's fallback, "
                   "ua = 0). Shaded: fallback periods. Solid green lines: a swap (another controller's command drove the "
                   "period); dashed: the scenario's kills and stops as launched (wall clock mapped to run time, see "
                   "above).");
  }
}

void add_histories_section(Page& page, const RunData& r, const Drivers& d) {
  const std::size_t n = r.t.size();
  const Axis taxis{"run time t", "s"};
  page.heading("Time histories", 2, "histories");
  const auto history = [&](const std::string& id, const std::string& title, const Axis& y,
                           const std::vector<std::pair<std::string, std::vector<double>>>& ss, const std::string& cap) {
    bool any = false;
    for (const auto& [name, v] : ss) any |= !v.empty();
    if (!any) return;
    Plot p(id, title);
    p.x(taxis).y(y).size(960, 300);
    for (const auto& [name, v] : ss)
      if (!v.empty()) p.line(name, r.t, v);
    d.decorate(p);
    page.figure(p, cap);
  };
  history("run-ab", "Body acceleration", {"Xb''", "m/s^2"}, {{"ab body acceleration", r.ab.v}},
          "Body acceleration as the plant measured it, with the controller events of the first figure.");
  history("run-x", "Displacements", {"displacement", "mm"},
          {{"xr road", scaled(r.xr.v, 1e3)}, {"xb body", scaled(r.xb.v, 1e3)}, {"xw wheel", scaled(r.xw.v, 1e3)}},
          "Road (rig base), body and wheel displacement.");
  if (!r.xw.v.empty() && !r.xb.v.empty()) {
    std::vector<double> susp(n), tyre;
    for (std::size_t k = 0; k < n; ++k) susp[k] = 1e3 * (r.xw.v[k] - r.xb.v[k]);
    if (!r.xr.v.empty()) {
      tyre.resize(n);
      for (std::size_t k = 0; k < n; ++k) tyre[k] = 1e3 * (r.xr.v[k] - r.xw.v[k]);
    }
    history("run-susp", "Suspension travel and tyre deflection", {"deflection", "mm"},
            {{"Xw - Xb suspension travel", susp}, {"Xr - Xw tyre deflection", tyre}}, "Suspension travel and tyre deflection.");
  }
  history("run-ua", "Servovalve command", {"ua", "V"}, {{"ua applied command", r.ua.v}},
          "The command applied in each period (0 in fallback periods).");
  history("run-fhyd", "Hydraulic force", {"Fhyd", "N"}, {{"Fhyd actuator force", r.fhyd.v}}, "Actuator force Ac (P1 - P2).");
}

void add_round_trip_section(Page& page, const RunData& r, const Drivers& d, const Deadlines& c, double h) {
  const std::size_t n = r.t.size();
  const auto& [late, fb, over, have_rt, med, p99, mx] = c;
  const Axis taxis{"run time t", "s"};
  page.heading("Command round trip", 2, "roundtrip");
  if (have_rt == 0) {
    page.paragraph("No round trip data: " + (r.round_trip_how.empty() ? std::string("none given") : r.round_trip_how));
  } else {
    Plot p("run-roundtrip", "Command round trip per period");
    p.x(taxis).y({"round trip", "ms", true}).size(960, 320);
    Series s;
    s.name = "round trip (measurement out -> command in)";
    s.kind = Kind::Points;
    s.x = r.t;
    s.y = r.round_trip_ms;
    s.width = 1.6;
    s.color = "#0072B2";
    p.add(s);
    Series miss;
    miss.name = "deadline miss (command late or missing)";
    miss.kind = Kind::Points;
    miss.color = "#D55E00";
    miss.width = 3;
    for (std::size_t k = 0; k < n; ++k)
      if (!r.on_time.empty() && r.on_time[k] == 0) {
        miss.x.push_back(r.t[k]);
        const double v = r.round_trip_ms[k];
        miss.y.push_back(std::isfinite(v) && v > 0 ? v : 1e3 * h);
      }
    if (!r.on_time.empty()) p.add(miss);
    p.hline({1e3 * h, fmt::format("deadline: one period, {:.3g} ms", 1e3 * h), "#b2182b"});
    d.decorate(p);
    page.figure(p, fmt::format("{} Log scale. {} of {} periods measured; median {:.3f} ms, 99th percentile {:.3f} ms, "
                               "max {:.3f} ms; {} above one period ({:.3g} ms); {} commands late or missing.",
                               r.round_trip_how, have_rt, n, med, p99, mx, over, 1e3 * h,
                               r.on_time.empty() ? std::string("-") : std::to_string(late)));
    const double hi = std::max({std::min(mx, 4 * std::max(p99, 1e3 * h)), 1e-3});
    std::size_t beyond = 0;
    for (double v : r.round_trip_ms)
      if (std::isfinite(v) && v > hi) ++beyond;
    Plot hp("run-roundtrip-hist", "Round-trip histogram");
    hp.x({"round trip", "ms"}).y({"periods", ""}).size(960, 300);
    hp.add(histogram("round trips", r.round_trip_ms, 60, 0.0, hi, "#0072B2"));
    hp.marker({med, "median", fmt::format("median {:.3f} ms", med), "#000000", true});
    hp.marker({p99, "p99", fmt::format("99th percentile {:.3f} ms", p99), "#555555", true});
    if (1e3 * h <= hi) hp.marker({1e3 * h, "deadline", fmt::format("deadline {:.3g} ms", 1e3 * h), "#b2182b", false});
    page.figure(hp, fmt::format("Distribution of the round trips above, 60 bins over [0, {:.3g}] ms{}.", hi,
                                beyond ? fmt::format("; {} round trips beyond (up to {:.3f} ms) are not drawn", beyond, mx)
                                       : std::string()));
  }
}

}  // namespace run_page

std::string render_run_page(const RunData& r) {
  using namespace run_page;
  check(r);
  const double h = period(r);
  const Drivers drivers = who_drove(r, h);
  Page page(r.title);
  page.paragraph("Source: " + r.source);
  for (const auto& note : r.notes) page.paragraph(note);
  const Deadlines deadlines = count_deadlines(r, drivers, h);
  add_controllers_section(page, r, drivers, deadlines, h);
  add_histories_section(page, r, drivers);
  add_round_trip_section(page, r, drivers, deadlines, h);
  page.heading("Run details", 2, "details");
  page.facts(r.facts, "run-facts");
  return page.render();
}

}  // namespace qcar::report
