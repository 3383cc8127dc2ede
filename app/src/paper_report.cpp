// The paper page (see paper_report.h).
#include "qcar/app/paper_report.h"

#include <chrono>
#include <limits>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <fmt/format.h>

#include "qcar/config/load.h"
#include "qcar/controller/frequency_response.h"
#include "qcar/controller/pole_assignment.h"
#include "qcar/plant/linear_model.h"
#include "qcar/report/page.h"
#include "qcar/report/plot.h"
#include "qcar/road/road.h"
#include "qcar/sim/closed_loop.h"

namespace qcar::app {

using namespace qcar::sim;  // the in-process runs and figures
namespace {

using nlohmann::json;
namespace rp = qcar::report;

const std::string kPS = "#0072B2";  // passive: blue
const std::string kAS = "#D55E00";  // PA active: vermilion

ClosedLoopResult run(const config::Params& p, plant::Mode mode, const std::string& law, const road::RoadSpec& road,
                     double duration = 0) {
  ClosedLoopScenario sc;
  sc.params = p;
  sc.mode = mode;
  sc.road = road;
  sc.controller = law;
  sc.duration = duration;
  return run_closed_loop(sc);
}

template <class F>
std::vector<double> col(const ClosedLoopResult& r, F f) {
  std::vector<double> v;
  v.reserve(r.samples.size());
  for (const auto& s : r.samples) v.push_back(f(s));
  return v;
}

std::vector<double> times(const ClosedLoopResult& r) {
  return col(r, [](const LoopSample& s) { return s.state.t; });
}

std::string num(double v) { return fmt::format("{:.4g}", v); }

/// A json rows array (name, unit, qcar, paper, rel_diff, note) as a table.
void rows_table(rp::Page& page, const json& rows, const std::string& id) {
  std::vector<std::vector<std::string>> t;
  for (const auto& x : rows) {
    std::string note;
    if (x.contains("agrees") && x["agrees"].get<bool>()) note = "agrees";
    else if (x.contains("why")) note = "differs: " + x["why"].get<std::string>();
    t.push_back({x["name"].get<std::string>(), x["unit"].get<std::string>(), fmt::format("{:.6g}", x["qcar"].get<double>()),
                 x["paper"].is_null() ? "-" : fmt::format("{:.6g}", x["paper"].get<double>()),
                 x.contains("rel_diff") ? fmt::format("{:+.1f} %", 100 * x["rel_diff"].get<double>()) : "", note});
  }
  page.table({"figure", "unit", "qcar", "paper", "difference", "note"}, t, id);
}

}  // namespace

std::pair<std::vector<double>, std::vector<double>> welch_psd(const std::vector<double>& x, double fs,
                                                              std::size_t seg) {
  if (seg < 8 || x.size() < seg)
    throw std::invalid_argument(fmt::format("welch_psd: {} samples, segment {}", x.size(), seg));
  const std::size_t nf = seg / 2;
  std::vector<double> w(seg);
  double wss = 0;
  for (std::size_t i = 0; i < seg; ++i) {
    w[i] = 0.5 - 0.5 * std::cos(2 * std::numbers::pi * static_cast<double>(i) / static_cast<double>(seg));
    wss += w[i] * w[i];
  }
  // Twiddles once; a plain radix-2 FFT would do too, but seg is a power of
  // two only by convention here, so a direct DFT by recurrence per bin is used
  // on decimated bins: cost seg * nf per segment (fine for the page's sizes).
  std::vector<double> S(nf, 0.0);
  std::size_t count = 0;
  std::vector<double> buf(seg);
  for (std::size_t s0 = 0; s0 + seg <= x.size(); s0 += seg / 2, ++count) {
    double mean = 0;
    for (std::size_t i = 0; i < seg; ++i) mean += x[s0 + i];
    mean /= static_cast<double>(seg);
    for (std::size_t i = 0; i < seg; ++i) buf[i] = (x[s0 + i] - mean) * w[i];
    for (std::size_t k = 1; k <= nf; ++k) {
      const double th = 2 * std::numbers::pi * static_cast<double>(k) / static_cast<double>(seg);
      const double c = std::cos(th), sn = std::sin(th);
      double zr = 1, zi = 0, re = 0, im = 0;
      for (std::size_t i = 0; i < seg; ++i) {
        re += buf[i] * zr;
        im -= buf[i] * zi;
        const double nr = zr * c - zi * sn;
        zi = zr * sn + zi * c;
        zr = nr;
      }
      S[k - 1] += (re * re + im * im);
    }
  }
  std::vector<double> f(nf), P(nf);
  for (std::size_t k = 1; k <= nf; ++k) {
    f[k - 1] = fs * static_cast<double>(k) / static_cast<double>(seg);
    P[k - 1] = (k == nf ? 1.0 : 2.0) * S[k - 1] / (static_cast<double>(count) * fs * wss);
  }
  return {f, P};
}

namespace paper_page {

Settings settings(const config::Params& table) {
  Settings s;
  s.general_friction = table;
  s.general_friction.friction.model = config::FrictionModel::General;
  s.general_friction_design = config::apply_preset(s.general_friction, config::Preset::PaperDesign);
  s.set_text = fmt::format("Parameter set: {}; control rate {:g} Hz; integrator {}.", table.source,
                           table.simulation.control_rate, table.simulation.method);
  return s;
}

StepRuns run_step_input(const config::Params& table, const Settings& ctx) {
  const auto step = road::RoadSpec::parse("step");
  StepRuns r;
  r.passive = run(ctx.general_friction, plant::Mode::Passive, "passive", step);
  r.active = run(ctx.general_friction, plant::Mode::Active, "pa", step);
  config::Params simple = table;
  simple.friction.model = config::FrictionModel::Simple;
  r.passive_simple = run(simple, plant::Mode::Passive, "passive", step);
  return r;
}

void add_intro(rp::Page& page, const Settings& ctx) {
  page.paragraph(
      "Each figure below is drawn from qcar's own simulation of the 1/4-car rig and stands for the figure of the "
      "paper (pa-controller-active-suspension) named in its caption; where the paper prints numbers, they are drawn "
      "as dashed reference lines and given in the caption. Passive (PS) is blue, PA active (AS) is vermilion "
      "throughout. " + ctx.set_text);
}

void add_text_and_tables(rp::Page& page, const json& report) {
  page.heading("What qcar paper prints", 2, "text");
  page.pre(render_paper_text(report), "paper-text");
  page.heading("Appendix: PA design steps (preset paper-design)", 3, "appendix");
  rows_table(page, report["appendix"]["rows"], "table-appendix");
  page.heading("Table III: step input, passive vs PA active, general friction (eq. 9) on", 3, "table3");
  rows_table(page, report["table3"]["rows"], "table-3");
  page.heading("Table IV: dominant modes and hydraulic force", 3, "table4");
  rows_table(page, report["table4"]["rows"], "table-4");
  page.heading("Section 9: ISO 8608 random road", 3, "section9");
  std::vector<std::vector<std::string>> t;
  for (const auto& x : report["section9"]["rows"])
    t.push_back({fmt::format("{:.0f}", x["speed_kmh"].get<double>()), x["plant"].get<std::string>(),
                 num(x["ps_ab_rms"].get<double>()), num(x["as_ab_rms"].get<double>()),
                 num(1e3 * x["ps_susp_rms"].get<double>()), num(1e3 * x["as_susp_rms"].get<double>()),
                 fmt::format("{:.1f}", x["ab_rms_reduction_pct"].get<double>()),
                 fmt::format("{:.1f}", x["susp_rms_increase_pct"].get<double>())});
  page.table({"speed [km/h]", "plant", "PS ab RMS [m/s^2]", "AS ab RMS [m/s^2]", "PS susp RMS [mm]",
              "AS susp RMS [mm]", "ab reduction [%]", "susp increase [%]"},
             t, "table-section9");
}

void add_friction_section(rp::Page& page, const config::Params& table, const StepRuns& r, const Settings& ctx) {
  const auto& ps = r.passive;
  const auto& ps_simple = r.passive_simple;
  const auto vb = [](const LoopSample& x) { return x.state.vb; };
  const auto ff = [](const LoopSample& x) { return x.state.ffric; };
  const std::string fric_text = fmt::format(
      "Friction [friction] of the parameter set (values assumed: the paper gives the forms only): Stribeck level "
      "Ce {:g} N, e1 {:g} m/s, Coulomb coefficient mu {:g}, viscous D {:g} N s/m, breakaway {:g} N.",
      table.friction.stribeck_level, table.friction.stribeck_velocity, table.friction.coulomb_coefficient,
      table.friction.viscous_coefficient, table.friction.breakaway_force);
  page.heading("Friction: Fig. 2 (and Figs. 3-4)", 2, "friction");
  {
    rp::Plot p("fig-friction-velocity", "Body-bearing friction force against body velocity (paper Fig. 2)");
    p.x({"body velocity Xb'", "m/s"}).y({"friction force Ffric", "N"}).size(960, 420);
    p.line("general friction, eq. 9 (PS, step input)", col(ps, vb), col(ps, ff), kPS);
    p.line("simple friction, eq. 10 (PS, step input)", col(ps_simple, vb), col(ps_simple, ff), "#009E73", true);
    page.figure(p, "Stands for the paper's Fig. 2 (general friction as a function of Vb: hysteresis loops, static "
                   "friction at Vb = 0 and the Stribeck dip just after it) and Figs. 3-4 (the simple form, without "
                   "hysteresis). Passive rig, step input of [road.step] (the demand of Fig. 11). " + fric_text +
                   " The paper prints no numbers for these figures. " + ctx.set_text);
  }
  {
    rp::Plot p("fig-friction-time", "Body-bearing friction force against time (step input, passive rig)");
    p.x({"t", "s"}).y({"friction force Ffric", "N"});
    p.line("general friction, eq. 9", times(ps), col(ps, ff), kPS);
    p.line("simple friction, eq. 10", times(ps_simple), col(ps_simple, ff), "#009E73", true);
    page.figure(p, "The same friction forces as a function of time: the stick phases (flat at the force the stuck "
                   "bearing holds) around each velocity reversal. " + fric_text + " " + ctx.set_text);
  }
}

void add_step_section(rp::Page& page, const config::Params& table, const StepRuns& r, const Settings& ctx) {
  const auto& ps = r.passive;
  const auto& as = r.active;
  const std::string& set_text = ctx.set_text;
  page.heading("Step input: passive vs PA active (Figs. 10-17, Tables III-IV)", 2, "step");
  const std::string step_set = fmt::format(
      "Step input of [road.step]: amplitude {:g} mm, filter {:g} s, PI road actuator Kp {:g} 1/s, Ki {:g} 1/s^2; "
      "general friction (eq. 9) on; PA gains of the paper-design set (convention 12). ",
      1e3 * table.step_road.amplitude, table.step_road.filter_time_constant, table.step_road.pi_proportional,
      table.step_road.pi_integral);
  const auto tp = times(ps), ta = times(as);
  const auto step_fig = [&](const std::string& id, const std::string& title, const rp::Axis& y, auto f,
                            const std::vector<rp::HLine>& refs, const std::string& caption, bool with_passive = true) {
    rp::Plot p(id, title);
    p.x({"t", "s"}).y(y);
    if (with_passive) p.line("PS passive", tp, col(ps, f), kPS);
    p.line("AS PA active", ta, col(as, f), kAS);
    for (const auto& h : refs) p.hline(h);
    page.figure(p, caption + " " + step_set + set_text);
  };
  {
    rp::Plot p("fig-step-road", "Road input: demand Xrd and rig base Xr (paper Fig. 11)");
    p.x({"t", "s"}).y({"displacement", "mm"});
    std::vector<double> d;
    for (double t : tp) d.push_back(1e3 * road::step_demand(table.step_road, t));
    p.line("Xrd demand (before the filter)", tp, d, "#000000", true);
    p.line("Xr road (PI road actuator)", tp, col(ps, [](const LoopSample& s) { return 1e3 * s.state.xr; }), "#009E73");
    page.figure(p, "Stands for Fig. 11 (the mixed ramp/step demand of +-50 mm through a first-order filter, and the "
                   "measured road input). " + step_set + set_text);
  }
  const auto ab = [](const LoopSample& s) { return s.state.ab; };
  step_fig("fig-step-ab", "Body acceleration, passive vs PA active (paper Fig. 10)", {"body acceleration Xb''", "m/s^2"}, ab,
           {{1.5, "paper PS +1.5", kPS}, {-2.14, "paper PS -2.14", kPS}, {1.43, "paper AS +1.43", kAS},
            {-1.35, "paper AS -1.35", kAS}},
           fmt::format("Stands for Fig. 10. Paper, Table III: PS +1.5 / -2.14 m/s^2, AS +1.43 / -1.35 m/s^2 "
                       "(improvement 5 % / 58.5 %); qcar: PS {:+.3f} / {:+.3f}, AS {:+.3f} / {:+.3f} m/s^2.",
                       metrics(ps).ab_max, metrics(ps).ab_min, metrics(as).ab_max, metrics(as).ab_min));
  {
    rp::Plot p("fig-step-xb", "Body and wheel displacement, passive vs PA active (paper Fig. 14)");
    p.x({"t", "s"}).y({"displacement", "mm"});
    p.line("PS body Xb", tp, col(ps, [](const LoopSample& s) { return 1e3 * s.state.xb; }), kPS);
    p.line("AS body Xb", ta, col(as, [](const LoopSample& s) { return 1e3 * s.state.xb; }), kAS);
    p.line("PS wheel Xw", tp, col(ps, [](const LoopSample& s) { return 1e3 * s.state.xw; }), kPS, true);
    p.line("AS wheel Xw", ta, col(as, [](const LoopSample& s) { return 1e3 * s.state.xw; }), kAS, true);
    page.figure(p, "Stands for Fig. 14 (wheel and body movements for PS and AS; the paper prints no numbers). " +
                       step_set + set_text);
  }
  const auto vb = [](const LoopSample& s) { return s.state.vb; };
  step_fig("fig-step-vb", "Body velocity, passive vs PA active (paper Figs. 12 and 16)", {"body velocity Xb'", "m/s"}, vb, {},
           "Stands for Fig. 16 (PS vs AS body velocity) and the simulated curve of Fig. 12; the paper prints no numbers.");
  const auto m_ps = metrics(ps), m_as = metrics(as);
  step_fig("fig-step-susp", "Suspension travel Xw - Xb, passive vs PA active (paper Figs. 13 and 17)",
           {"suspension travel Xw - Xb", "cm"}, [](const LoopSample& s) { return 100 * (s.state.xw - s.state.xb); },
           {{1.81, "paper PS +1.81", kPS}, {-3.29, "paper PS -3.29", kPS}, {2.43, "paper AS +2.43", kAS},
            {-4.42, "paper AS -4.42", kAS}},
           fmt::format("Stands for Figs. 13 and 17. Paper, Table III: PS +1.81 / -3.29 cm, AS +2.43 / -4.42 cm (34.2 % "
                       "more); qcar: PS {:+.3f} / {:+.3f}, AS {:+.3f} / {:+.3f} cm.",
                       100 * m_ps.susp_max, 100 * m_ps.susp_min, 100 * m_as.susp_max, 100 * m_as.susp_min));
  step_fig("fig-step-tyre", "Tyre deflection Xr - Xw, passive vs PA active (Table III)", {"tyre deflection Xr - Xw", "cm"},
           [](const LoopSample& s) { return 100 * (s.state.xr - s.state.xw); },
           {{0.13, "paper PS +0.13", kPS}, {-0.287, "paper PS -0.287", kPS}, {0.133, "paper AS +0.133", kAS},
            {-0.298, "paper AS -0.298", kAS}},
           fmt::format("Table III: PS +0.13 / -0.287 cm, AS +0.133 / -0.298 cm; qcar: PS {:+.3f} / {:+.3f}, AS {:+.3f} / "
                       "{:+.3f} cm (the table's kt is stiffer than the paper's design implies, see the table above).",
                       100 * m_ps.tyre_max, 100 * m_ps.tyre_min, 100 * m_as.tyre_max, 100 * m_as.tyre_min));
  step_fig("fig-step-ua", "Servovalve command ua of the PA controller (paper Fig. 15)", {"servovalve command ua", "V"},
           [](const LoopSample& s) { return s.ua; }, {{4.65, "paper 4.65 V", kAS}, {-2.52, "paper -2.52 V", kAS}},
           fmt::format("Stands for Fig. 15 (the PA controller as a function of time). Paper, Table III: applied voltage "
                       "-ve 4.65 V, +ve -2.52 V (signs as printed); qcar: max {:+.3f} V, min {:+.3f} V.",
                       m_as.ua_max, m_as.ua_min),
           false);
  step_fig("fig-step-fhyd", "Hydraulic force Fhyd of the PA active rig (Table IV)", {"hydraulic force Fhyd", "N"},
           [](const LoopSample& s) { return s.state.fhyd; }, {{305, "paper +305 N", kAS}, {-561, "paper -561 N", kAS}},
           fmt::format("Paper, Table IV: +305 / -561 N; qcar: {:+.1f} / {:+.1f} N.", m_as.fhyd_max, m_as.fhyd_min), false);
}

void add_iso_section(rp::Page& page, const json& report, const config::Params& table, const PaperOptions& opt,
                     const Settings& ctx) {
  page.heading("ISO 8608 random road (eq. 2, Fig. 18, section 9)", 2, "iso");
  add_iso_psd_figure(page, table, opt, ctx);
  add_iso_time_figure(page, table, opt, ctx);
  add_iso_speed_figures(page, report, table, opt, ctx);
}

void add_iso_psd_figure(rp::Page& page, const config::Params& table, const PaperOptions& opt, const Settings& ctx) {
  const auto& iso = table.iso_road;
  const std::string& set_text = ctx.set_text;
  rp::Plot p("fig-iso-psd", "Generated road profile PSD against the ISO 8608 classes (eq. 2)");
  const double phi_lo = road::iso_psd(iso, iso.reference_psd.begin()->first, iso.omega_high) / 10;
  const double phi_hi = road::iso_psd(iso, iso.reference_psd.rbegin()->first, iso.omega_low) * 10;
  p.x({"spatial frequency Omega", "rad/m", true, 0.01, 30.0})
      .y({"displacement PSD Phi(Omega)", "m^3", true, phi_lo, phi_hi})
      .size(960, 460);
  std::vector<double> om;
  for (double lg = -2; lg <= std::log10(iso.omega_high * 1.5); lg += 0.02) om.push_back(std::pow(10.0, lg));
  const std::vector<std::string> class_colors = {"#009E73", "#56B4E9", "#E69F00", "#0072B2", "#D55E00"};
  int ci = 0;
  for (const auto& [cls, ref] : iso.reference_psd) {
    std::vector<double> phi, lo, hi;
    for (double o : om) {
      const double v = o <= iso.omega_high ? road::iso_psd(iso, cls, o) : NAN;
      phi.push_back(v);
      lo.push_back(v / 2);
      hi.push_back(v * 2);
    }
    const std::string c = class_colors[ci++ % class_colors.size()];
    p.line(fmt::format("class {} (eq. 2)", cls), om, phi, c, true);
    rp::Series b;
    b.name = fmt::format("class {} band edge", cls);
    b.x = om;
    b.y = hi;
    b.color = c;
    b.width = 0.6;
    b.legend = false;
    p.add(b);
  }
  const double fs = 400.0;
  const std::size_t seg = 8192;
  const std::vector<std::string> speed_colors = {"#000000", "#CC79A7", "#56B4E9"};
  std::size_t si = 0;
  for (double kmh : iso.speeds_kmh) {
    road::RoadSpec spec;
    spec.kind = road::RoadSpec::Kind::Iso;
    spec.iso_class = opt.iso_class;
    spec.speed_kmh = kmh;
    spec.seed = opt.seed;
    auto src = road::make_road(spec, table, fs);
    std::vector<double> xr(static_cast<std::size_t>(fs * 100));
    for (auto& v : xr) v = src->next().xr;
    const auto [f, S] = welch_psd(xr, fs, seg);
    const double v = kmh / 3.6;
    // Averaged over bands of 1/20 decade (the tones are resolved one by one
    // at the higher speeds: a comb, not a readable line).
    std::vector<double> om, phi;
    long band = std::numeric_limits<long>::min();
    double so = 0, sp = 0;
    int cnt = 0;
    const auto flush = [&] {
      if (cnt) om.push_back(so / cnt), phi.push_back(sp / cnt);
      so = sp = 0;
      cnt = 0;
    };
    for (std::size_t k = 0; k < f.size(); ++k) {
      const double o = 2 * std::numbers::pi * f[k] / v;
      if (o > iso.omega_high) break;  // eq. 2 is zero above OmegaN: leakage only
      const long b = static_cast<long>(std::floor(std::log10(o) * 20));
      if (b != band) flush(), band = b;
      so += o;
      // Eq. 4 (convention 7): A_n^2 = Phi dOmega / pi, so var = sum Phi dOmega / (2 pi) and Phi = S(f) v;
      // the one-sided option A_n^2 = 2 Phi dOmega gives Phi = S(f) v / (2 pi).
      sp += iso.one_sided_amplitude ? S[k] * v / (2 * std::numbers::pi) : S[k] * v;
      ++cnt;
    }
    flush();
    p.line(fmt::format("generated class {} at {:.0f} km/h (Welch)", opt.iso_class, kmh), om, phi,
           speed_colors[si++ % speed_colors.size()]);
  }
  page.figure(p, fmt::format(
                     "Eq. 2 for classes A-E (dashed; reference PSD Phi(Omega0) at Omega0 = 1 rad/m from Table I: {}; waviness "
                     "w = {:g}, flat below Omega1 = {:g} rad/m, zero above OmegaN = {:g} rad/m; thin lines: the upper "
                     "edge of each class band, twice its reference, half way (geometrically) to the next class) and "
                     "the PSD of the profile qcar's road source generates (class {}, seed {}, N = {} tones, eqs. 4 "
                     "and 6), estimated from 100 s sampled at 400 Hz by Welch's method (Hann, 8192 samples, 50 % "
                     "overlap) and averaged over bands of 1/20 decade, at each of the paper's speeds: the same road in space at every "
                     "speed.",
                     [&] {
                       std::string t;
                       for (const auto& [c, v] : iso.reference_psd) t += fmt::format("{}{} {:g} m^3", t.empty() ? "" : ", ", c, v);
                       return t;
                     }(),
                     iso.waviness, iso.omega_low, iso.omega_high, opt.iso_class, opt.seed, iso.n_waves) +
                     " " + set_text);
}

void add_iso_time_figure(rp::Page& page, const config::Params& table, const PaperOptions& opt, const Settings& ctx) {
  const auto& iso = table.iso_road;
  const std::string& set_text = ctx.set_text;
  const config::Params& fr_design = ctx.general_friction_design;
  const auto ab = [](const LoopSample& s) { return s.state.ab; };
  // Fig. 18: the time responses at the paper's speeds (paper-design plant, where the claim holds).
  rp::Plot p("fig-iso-time", fmt::format("Body acceleration on the class {} road, passive vs PA active (paper Fig. 18)",
                                         opt.iso_class));
  p.x({"t", "s"}).y({"body acceleration Xb''", "m/s^2"}).size(960, 380);
  const double kmh = iso.speeds_kmh.size() > 1 ? iso.speeds_kmh[1] : iso.speeds_kmh.front();
  road::RoadSpec spec;
  spec.kind = road::RoadSpec::Kind::Iso;
  spec.iso_class = opt.iso_class;
  spec.speed_kmh = kmh;
  spec.seed = opt.seed;
  const auto rps = run(fr_design, plant::Mode::Passive, "passive", spec, iso.duration);
  const auto ras = run(fr_design, plant::Mode::Active, "pa", spec, iso.duration);
  p.line(fmt::format("PS passive, {:.0f} km/h", kmh), times(rps), col(rps, ab), kPS);
  p.line(fmt::format("AS PA active, {:.0f} km/h", kmh), times(ras), col(ras, ab), kAS);
  page.figure(p, fmt::format("Stands for Fig. 18 (time responses under random road excitation; the paper prints no "
                             "numbers, only the claim that active lowers the body acceleration at every speed). Class "
                             "{} road at {:.0f} km/h, seed {}, {:g} s, general friction on, on the paper-design plant "
                             "(preset paper-design: the plant the PA gains were designed on). RMS: PS {:.4f}, AS {:.4f} "
                             "m/s^2. The other speeds and the nominal plant are in the next two figures. ",
                             opt.iso_class, kmh, opt.seed, iso.duration, metrics(rps).ab_rms, metrics(ras).ab_rms) +
                     set_text);
}

void add_iso_speed_figures(rp::Page& page, const json& report, const config::Params& table, const PaperOptions& opt,
                           const Settings& ctx) {
  const auto& iso = table.iso_road;
  const std::string& set_text = ctx.set_text;
  const auto& rows = report["section9"]["rows"];
  for (const bool accel : {true, false}) {
    rp::Plot p(accel ? "fig-iso-speed-ab" : "fig-iso-speed-susp",
               fmt::format("Class {} road: RMS {} against speed (section 9)", opt.iso_class,
                           accel ? "body acceleration" : "suspension travel"));
    p.x({"vehicle speed", "km/h", false, iso.speeds_kmh.front() - 10, iso.speeds_kmh.back() + 10}).y({accel ? "RMS body acceleration" : "RMS suspension travel Xw - Xb",
                                      accel ? "m/s^2" : "mm", false, 0.0, std::nullopt});
    p.size(960, 360);
    for (const std::string plant_name : {"nominal", "paper-design"})
      for (const bool active : {false, true}) {
        rp::Series s;
        s.name = fmt::format("{} on the {} plant", active ? "AS PA active" : "PS passive", plant_name);
        s.color = active ? kAS : kPS;
        s.dashed = plant_name == "paper-design";
        s.width = 2;
        for (const auto& x : rows)
          if (x["plant"].get<std::string>() == plant_name) {
            s.x.push_back(x["speed_kmh"].get<double>());
            const std::string key = std::string(active ? "as_" : "ps_") + (accel ? "ab_rms" : "susp_rms");
            s.y.push_back((accel ? 1.0 : 1e3) * x[key].get<double>());
          }
        rp::Series pts = s;
        pts.kind = rp::Kind::Points;
        pts.width = 3.5;
        pts.legend = false;
        pts.name = s.name + " (points)";
        p.add(s);
        p.add(pts);
      }
    page.figure(p, fmt::format(
                       "Section 9: class {} road (seed {}), {:g} s at each of the paper's speeds, general friction on; "
                       "solid: the nominal plant (the table's kt and V), dashed: the paper-design plant. The paper "
                       "prints no numbers; it claims that active lowers the body acceleration at every speed, at the "
                       "cost of more suspension travel. In qcar the claim holds on the nominal plant: {}; on the "
                       "paper-design plant: {}. Why: {}",
                       opt.iso_class, opt.seed, iso.duration,
                       report["section9"]["claim_holds_nominal"].get<bool>() ? "yes" : "no",
                       report["section9"]["claim_holds_paper_design"].get<bool>() ? "yes" : "no",
                       report["section9"]["why"].get<std::string>()) +
                       " " + set_text);
  }
}

void add_transmissibility_section(rp::Page& page, const config::Params& table, const Settings& ctx) {
  const std::string& set_text = ctx.set_text;
  page.heading("Road-to-body transmissibility (Table IV, section 8)", 2, "transmissibility");
  const controller::PaDesign d = controller::design_for_law(table);
  const auto pl_nom = plant::passive_linear_model(table);
  const auto pl_des = plant::passive_linear_model(config::apply_preset(table, config::Preset::PaperDesign));
  const auto al_nom = plant::active_linear_model(table);
  const auto al_des = plant::active_linear_model(config::apply_preset(table, config::Preset::PaperDesign));
  rp::Plot p("fig-transmissibility", "Road-to-body transmissibility |Xb / Xr|, passive vs PA (linear models)");
  p.x({"frequency f", "Hz", true}).y({"|Xb / Xr|", "", true}).size(960, 440);
  const auto curve = [&](const std::string& name, const std::string& c, bool dashed, auto H) {
    const auto pts = controller::frequency_response(H, 0.1, 100.0, 600);
    std::vector<double> f, g;
    for (const auto& q : pts) f.push_back(q.f_hz), g.push_back(q.gain);
    p.line(name, f, g, c, dashed);
    return controller::gain_peak(H, 0.1, 100.0);
  };
  const auto k1 = curve("PS passive, nominal plant", kPS, false,
                        [&](double f) { return controller::body_transfer_passive(pl_nom, f); });
  const auto k2 = curve("PS passive, paper-design plant", kPS, true,
                        [&](double f) { return controller::body_transfer_passive(pl_des, f); });
  const auto k3 = curve("AS PA, gains on the nominal plant", kAS, false,
                        [&](double f) { return controller::body_transfer_active(al_nom, d.K, f); });
  const auto k4 = curve("AS PA, gains on the paper-design plant (their design model)", kAS, true,
                        [&](double f) { return controller::body_transfer_active(al_des, d.K, f); });
  p.hline({1.0, "|Xb/Xr| = 1", "#555555"});
  page.figure(p, fmt::format(
                     "Linear models of eq. 35 (friction off: it has no linearisation at rest), Xb/Xr at s = j 2 pi f "
                     "(controller/src/frequency_response.cpp). The PA gains K = [{:.4g}, {:.4g}, {:.4g}, {:.4g}, {:.4g}] "
                     "are those the law runs (designed on the paper-design set, convention 12); solid: placed on the "
                     "nominal plant (table kt and V), dashed: on the paper-design plant they were designed for. "
                     "Peaks: PS nominal {:.3g} at {:.3g} Hz, PS paper-design {:.3g} at {:.3g} Hz, PA nominal {:.3g} at "
                     "{:.3g} Hz, PA paper-design {:.3g} at {:.3g} Hz. Paper, Table IV: PS dominant mode 1.4 Hz, "
                     "damping 0.15; AS 1.6 Hz, 0.76 ('the magnitude response is dramatically reduced around the "
                     "natural frequency of the car body and its peak shifts slightly to a higher frequency').",
                     d.K[0], d.K[1], d.K[2], d.K[3], d.K[4], k1.gain, k1.f_hz, k2.gain, k2.f_hz, k3.gain, k3.f_hz,
                     k4.gain, k4.f_hz) +
                     " " + set_text);
}

}  // namespace paper_page

std::string render_paper_report(const json& report, const config::Params& table, const PaperOptions& opt) {
  using namespace paper_page;
  const auto t_start = std::chrono::steady_clock::now();
  const Settings ctx = settings(table);
  rp::Page page("qcar paper: the paper's comparisons and figures, reproduced");
  add_intro(page, ctx);
  add_text_and_tables(page, report);
  const StepRuns step = run_step_input(table, ctx);
  add_friction_section(page, table, step, ctx);
  add_step_section(page, table, step, ctx);
  add_iso_section(page, report, table, opt, ctx);
  add_transmissibility_section(page, table, ctx);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  page.paragraph(fmt::format("Figures simulated and drawn in {:.1f} s.", secs));
  return page.render();
}

}  // namespace qcar::app

#include <unistd.h>

#include <filesystem>

namespace qcar::app {
std::string check_report_path(const std::string& path) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(path).has_parent_path() ? fs::path(path).parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return fmt::format("directory '{}' does not exist", dir.string());
  if (fs::is_directory(path, ec)) return "is a directory";
  if (::access(dir.c_str(), W_OK) != 0) return fmt::format("directory '{}' is not writable", dir.string());
  return "";
}
}  // namespace qcar::app
