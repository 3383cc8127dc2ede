// Reproduction of the paper's comparisons (see paper.h).
#include "qcar/sim/paper.h"

#include <cmath>
#include <complex>
#include <sstream>

#include <Eigen/Eigenvalues>
#include <fmt/format.h>

#include "qcar/config/load.h"
#include "qcar/controller/pole_assignment.h"
#include "qcar/plant/linear_model.h"
#include "qcar/sim/closed_loop.h"

namespace qcar::sim {
namespace {

using nlohmann::json;

// One compared figure. `why` explains a difference beyond the tolerance.
json row(const std::string& name, const std::string& unit, double qcar, std::optional<double> paper,
         double tol, const std::string& why) {
  json r{{"name", name}, {"unit", unit}, {"qcar", qcar}};
  if (paper) {
    r["paper"] = *paper;
    const double rel = *paper != 0 ? (qcar - *paper) / std::abs(*paper) : (qcar == 0 ? 0.0 : INFINITY);
    r["rel_diff"] = rel;
    const bool agrees = std::abs(rel) <= tol;
    r["agrees"] = agrees;
    if (!agrees) r["why"] = why;
  } else {
    r["paper"] = nullptr;
    r["why"] = why;
  }
  return r;
}

struct Mode2 {
  double wn_hz, zeta;
};

// Dominant (lowest-frequency oscillatory) mode of a real matrix.
Mode2 dominant_mode(const Eigen::MatrixXd& A) {
  Eigen::EigenSolver<Eigen::MatrixXd> es(A);
  Mode2 best{INFINITY, 0};
  for (int i = 0; i < es.eigenvalues().size(); ++i) {
    const std::complex<double> l = es.eigenvalues()[i];
    if (l.imag() <= 1e-9) continue;
    const double wn = std::abs(l);
    if (wn / (2 * M_PI) < best.wn_hz) best = {wn / (2 * M_PI), -l.real() / wn};
  }
  return best;
}

json poles_json(const std::array<std::complex<double>, 5>& p) {
  json a = json::array();
  for (const auto& z : p) a.push_back({z.real(), z.imag()});
  return a;
}

json appendix(const config::Params& table) {
  const config::Params pd = config::apply_preset(table, config::Preset::PaperDesign);
  const controller::PaDesign d = controller::design_pole_assignment(pd);
  const std::string why_poly =
      "the paper prints 3-4 significant digits; the [paper_design] values (kt, V, B[3]) are inferred, "
      "not printed, so agreement is to about four digits";
  json rows = json::array();
  rows.push_back(row("|Mc|", "", d.controllability_det, -8.5978e23, 0.005, why_poly));
  const std::array<double, 5> a_paper = {0.0, 10817345.3, 351225.5, 20608.27, 133.38};
  for (int i = 0; i < 5; ++i)
    rows.push_back(row(fmt::format("a{}", i), "", d.open_loop_poly[i],
                       i == 0 ? std::optional<double>{} : std::optional<double>{a_paper[i]}, 0.001,
                       i == 0 ? "the paper's polynomial has no s^0 term (Xb - Xw does not feed back in A: a0 = 0)"
                              : why_poly));
  const std::array<double, 5> alpha_paper = {3.97e7, 7.76e6, 6.83e5, 2.01e4, 2.38e2};
  for (int i = 0; i < 5; ++i)
    rows.push_back(row(fmt::format("alpha{}", i), "", d.desired_poly[i], alpha_paper[i], 0.01, why_poly));
  const std::array<double, 5> K_paper = {-2.27, 6.45, 0.0014, 19.8, 230.7};
  const std::array<double, 5> K1_paper = {-0.0035, 0.0098, 0.21, 785.33, 2608.34};
  for (int i = 0; i < 5; ++i)
    rows.push_back(row(fmt::format("K[{}]", i), "", d.K[i], K_paper[i], 0.02,
                       i == 2 ? "K[2] (on Fhyd) is printed with two significant digits only" : why_poly));
  for (int i = 0; i < 5; ++i)
    rows.push_back(row(fmt::format("K1[{}]", i), "", d.K1[i], K1_paper[i], 0.02,
                       "K1 = N^-1 K K2 with the transducer gains implied by the paper's own K and K1"));
  return {{"preset", "paper-design"},
          {"rows", rows},
          {"desired_poles", poles_json(d.desired_poles)},
          {"closed_loop_poles", poles_json(d.closed_loop_poles)},
          {"controllability_rank", d.controllability_rank}};
}

ClosedLoopResult step_run(const config::Params& p, plant::Mode mode, const std::string& law) {
  ClosedLoopScenario sc;
  sc.params = p;
  sc.mode = mode;
  sc.road = road::RoadSpec::parse("step");
  sc.controller = law;
  return run_closed_loop(sc);
}

}  // namespace

json reproduce_paper(const config::Params& table, const PaperOptions& opt) {
  json report;
  report["appendix"] = appendix(table);

  // The paper's own comparisons run with its general friction model (eq. 9),
  // convention 11; the PA gains are the paper-design ones (convention 12).
  config::Params fr = table;
  fr.friction.model = config::FrictionModel::General;

  const auto ps = step_run(fr, plant::Mode::Passive, "passive");
  const auto as = step_run(fr, plant::Mode::Active, "pa");
  const ResponseMetrics mp = metrics(ps), ma = metrics(as);
  const double tol = opt.tolerance;
  const std::string why_step =
      "the paper does not print its step demand's timing, filter constant, PI gains or friction values; "
      "qcar uses the reference set's assumed values ([road.step], [friction]), so peaks differ";
  const std::string why_asym =
      "the paper's +ve/-ve asymmetry comes from its rig's measured demand; qcar's default profile "
      "(0 -> +A -> -A -> 0) only approximates it";
  json t3 = json::array();
  t3.push_back(row("PS body acceleration +ve", "m/s^2", mp.ab_max, 1.5, tol, why_step));
  t3.push_back(row("PS body acceleration -ve", "m/s^2", -mp.ab_min, 2.14, tol, why_step));
  t3.push_back(row("AS body acceleration +ve", "m/s^2", ma.ab_max, 1.43, tol, why_step));
  t3.push_back(row("AS body acceleration -ve", "m/s^2", -ma.ab_min, 1.35, tol, why_step));
  t3.push_back(row("PS suspension Xw-Xb +ve", "cm", 100 * mp.susp_max, 1.81, tol, why_asym));
  t3.push_back(row("PS suspension Xw-Xb -ve", "cm", -100 * mp.susp_min, 3.29, tol, why_asym));
  t3.push_back(row("AS suspension Xw-Xb +ve", "cm", 100 * ma.susp_max, 2.43, tol, why_asym));
  t3.push_back(row("AS suspension Xw-Xb -ve", "cm", -100 * ma.susp_min, 4.42, tol, why_asym));
  const std::string why_tyre =
      "tyre deflection scales with kt: the NOTATION kt = 9.2e5 N/m gives a stiffer tyre than the paper's "
      "own design implies (2.8e5 N/m, [paper_design])";
  t3.push_back(row("PS tyre Xr-Xw +ve", "cm", 100 * mp.tyre_max, 0.13, tol, why_tyre));
  t3.push_back(row("PS tyre Xr-Xw -ve", "cm", -100 * mp.tyre_min, 0.287, tol, why_tyre));
  t3.push_back(row("AS tyre Xr-Xw +ve", "cm", 100 * ma.tyre_max, 0.133, tol, why_tyre));
  t3.push_back(row("AS tyre Xr-Xw -ve", "cm", -100 * ma.tyre_min, 0.298, tol, why_tyre));
  const std::string why_ua =
      "the paper prints +ve -2.52 V / -ve 4.65 V (signs as printed); the servovalve gain ka and the flow "
      "constant are partly assumed, so the command needed for the same force differs";
  t3.push_back(row("AS ua max (paper: 'applied voltage -ve')", "V", ma.ua_max, 4.65, tol, why_ua));
  t3.push_back(row("AS ua min (paper: 'applied voltage +ve')", "V", ma.ua_min, -2.52, tol, why_ua));
  const auto pct = [](double ps_, double as_) { return 100.0 * (ps_ - as_) / ps_; };
  json improvement{{"body_acceleration_pos_pct", pct(mp.ab_max, ma.ab_max)},
                   {"body_acceleration_neg_pct", pct(-mp.ab_min, -ma.ab_min)},
                   {"paper_body_acceleration_pos_pct", 5.0},
                   {"paper_body_acceleration_neg_pct", 58.5}};
  report["table3"] = {{"rows", t3}, {"improvement", improvement}, {"friction", "general"}, {"road", "step"}};

  // Table IV: modes of the linear models (friction off: friction has no
  // linearisation at rest), peak Fhyd from the step run above.
  const auto pl = plant::passive_linear_model(table);
  const Mode2 m_ps = dominant_mode(pl.A);
  const controller::PaDesign dlaw = controller::design_for_law(table);
  const auto al = plant::active_linear_model(table);
  Eigen::Matrix<double, 1, 5> K;
  for (int i = 0; i < 5; ++i) K(0, i) = dlaw.K[i];
  const Mode2 m_as = dominant_mode(al.A - al.B * K);
  const Mode2 m_as_design = dominant_mode(dlaw.A - dlaw.B * K);
  const std::string why_ps =
      "the linear passive rig with the NOTATION values has its body mode at sqrt(ks kt/(ks+kt)/Mb); the "
      "paper's 1.4 Hz / 0.15 were identified on the rig with friction, which adds damping";
  const std::string why_as =
      "the paper-design gains placed on the nominal plant (table kt and V) do not land on the designed "
      "poles: pole assignment holds only for the model it was designed on";
  json t4 = json::array();
  t4.push_back(row("PS dominant natural frequency", "Hz", m_ps.wn_hz, 1.4, tol, why_ps));
  t4.push_back(row("PS damping ratio", "", m_ps.zeta, 0.15, tol, why_ps));
  t4.push_back(row("AS dominant natural frequency (design model)", "Hz", m_as_design.wn_hz, 1.6, tol,
                   "the paper rounds its 1.56 Hz design value to 1.6"));
  t4.push_back(row("AS damping ratio (design model)", "", m_as_design.zeta, 0.76, tol, "-"));
  t4.push_back(row("AS dominant natural frequency (nominal plant)", "Hz", m_as.wn_hz, 1.6, tol, why_as));
  t4.push_back(row("AS damping ratio (nominal plant)", "", m_as.zeta, 0.76, tol, why_as));
  t4.push_back(row("AS hydraulic force +ve", "N", ma.fhyd_max, 305.0, tol, why_step));
  t4.push_back(row("AS hydraulic force -ve", "N", -ma.fhyd_min, 561.0, tol, why_step));
  report["table4"] = {{"rows", t4}};

  // Section 9: random road, three speeds, 10 s each; on the nominal plant
  // and on the plant the gains were designed for ([paper_design]).
  json s9 = json::array();
  bool holds_nominal = true, holds_design = true;
  const config::Params fr_design = config::apply_preset(fr, config::Preset::PaperDesign);
  for (double kmh : table.iso_road.speeds_kmh) {
    for (const config::Params* set : std::array<const config::Params*, 2>{&fr, &fr_design}) {
      ClosedLoopScenario sc;
      sc.params = *set;
      sc.road.kind = road::RoadSpec::Kind::Iso;
      sc.road.iso_class = opt.iso_class;
      sc.road.speed_kmh = kmh;
      sc.road.seed = opt.seed;
      sc.duration = table.iso_road.duration;
      sc.mode = plant::Mode::Passive;
      sc.controller = "passive";
      const ResponseMetrics p = metrics(run_closed_loop(sc));
      sc.mode = plant::Mode::Active;
      sc.controller = "pa";
      const ResponseMetrics a = metrics(run_closed_loop(sc));
      const bool nominal = set == &fr;
      (nominal ? holds_nominal : holds_design) &= a.ab_rms < p.ab_rms;
      s9.push_back({{"speed_kmh", kmh},
                    {"plant", nominal ? "nominal" : "paper-design"},
                    {"ps_ab_rms", p.ab_rms}, {"as_ab_rms", a.ab_rms},
                    {"ps_susp_rms", p.susp_rms}, {"as_susp_rms", a.susp_rms},
                    {"ab_rms_reduction_pct", 100.0 * (p.ab_rms - a.ab_rms) / p.ab_rms},
                    {"susp_rms_increase_pct", 100.0 * (a.susp_rms - p.susp_rms) / p.susp_rms}});
    }
  }
  report["section9"] = {
      {"road_class", std::string(1, opt.iso_class)},
      {"seed", opt.seed},
      {"rows", s9},
      {"paper_claim", "active lowers body acceleration at every speed, at the cost of more suspension travel "
                      "(Fig. 18, no figures printed)"},
      {"claim_holds_nominal", holds_nominal},
      {"claim_holds_paper_design", holds_design},
      {"why",
       "on the nominal plant (table V = 7.13e-5 m^3) the oil column is stiff, 2 beta Ac^2 / V = 2.4e6 N/m, 83 times "
       "ks, so the road's content above the body mode reaches the body; the paper's gains were designed on "
       "V = 4.223e-4 m^3 (6x softer) and kt = 2.8e5 N/m, where the claim holds. Suspension travel falls rather "
       "than rises in qcar: the PA gains on Xb - Xw and Xw - Xr hold the body to the wheel."}};
  return report;
}

std::string render_paper_text(const json& r) {
  std::ostringstream o;
  auto table = [&](const std::string& title, const json& rows) {
    o << "\n" << title << "\n";
    o << fmt::format("  {:<48} {:>14} {:>14} {:>9}  {}\n", "figure", "qcar", "paper", "diff", "note");
    for (const auto& x : rows) {
      const std::string unit = x["unit"].get<std::string>();
      const std::string name = x["name"].get<std::string>() + (unit.empty() ? "" : " [" + unit + "]");
      const std::string paper = x["paper"].is_null() ? "-" : fmt::format("{:.6g}", x["paper"].get<double>());
      const std::string diff =
          x.contains("rel_diff") ? fmt::format("{:+.1f}%", 100 * x["rel_diff"].get<double>()) : "";
      std::string note;
      if (x.contains("agrees") && x["agrees"].get<bool>()) note = "agrees";
      else if (x.contains("why")) note = "differs: " + x["why"].get<std::string>();
      o << fmt::format("  {:<48} {:>14.6g} {:>14} {:>9}  {}\n", name, x["qcar"].get<double>(), paper, diff, note);
    }
  };
  o << "qcar paper: the paper's comparisons reproduced (paper = printed value)\n";
  table("Appendix: PA design steps (preset paper-design)", r["appendix"]["rows"]);
  table("Table III: step input, passive (PS) vs PA active (AS), general friction (eq. 9) on", r["table3"]["rows"]);
  const auto& imp = r["table3"]["improvement"];
  o << fmt::format("  body-acceleration improvement +ve {:.1f}% (paper 5.0%), -ve {:.1f}% (paper 58.5%)\n",
                   imp["body_acceleration_pos_pct"].get<double>(), imp["body_acceleration_neg_pct"].get<double>());
  table("Table IV: dominant modes and hydraulic force", r["table4"]["rows"]);
  o << "\nSection 9: ISO 8608 class " << r["section9"]["road_class"].get<std::string>()
    << " random road, 10 s, general friction on\n";
  o << fmt::format("  {:>6} {:>13} {:>10} {:>10} {:>11} {:>11} {:>8} {:>8}\n", "km/h", "plant", "PS ab rms",
                   "AS ab rms", "PS susp rms", "AS susp rms", "ab -%", "susp +%");
  for (const auto& x : r["section9"]["rows"])
    o << fmt::format("  {:>6.0f} {:>13} {:>10.4f} {:>10.4f} {:>11.5f} {:>11.5f} {:>8.1f} {:>8.1f}\n",
                     x["speed_kmh"].get<double>(), x["plant"].get<std::string>(), x["ps_ab_rms"].get<double>(),
                     x["as_ab_rms"].get<double>(), x["ps_susp_rms"].get<double>(), x["as_susp_rms"].get<double>(),
                     x["ab_rms_reduction_pct"].get<double>(), x["susp_rms_increase_pct"].get<double>());
  o << "  paper: " << r["section9"]["paper_claim"].get<std::string>() << "\n  -> on the nominal plant "
    << (r["section9"]["claim_holds_nominal"].get<bool>() ? "holds" : "does NOT hold")
    << "; on the paper-design plant " << (r["section9"]["claim_holds_paper_design"].get<bool>() ? "holds" : "does NOT hold")
    << "\n  why: " << r["section9"]["why"].get<std::string>() << "\n";
  return o.str();
}

}  // namespace qcar::sim
