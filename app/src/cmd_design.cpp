// `qcar design`: the pole-assignment design of the paper's appendix, every
// intermediate (eqs. 40-54), beside the paper's printed values.
#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <iostream>
#include <memory>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "qcar/config/params.h"
#include "qcar/controller/pole_assignment.h"
#include "qcar/idl/node.h"
#include "qcar/cli/cli.h"
#include "qcar/app/commands.h"
#include "qcar/app/cli_util.h"
#include "qcar/cli/params.h"

namespace qcar::app {

namespace {

using nlohmann::json;

// The appendix's printed values (computed by the paper on what qcar calls
// the [paper_design] set; docs/model-conventions.md, convention 12).
struct PaperAppendix {
  double det = -8.5978e23;
  int rank = 5;
  std::array<std::optional<double>, 5> a{std::nullopt, 10817345.3, 351225.5, 20608.27, 133.38};
  std::array<double, 5> alpha{3.97e7, 7.76e6, 6.83e5, 2.01e4, 2.38e2};
  std::array<std::complex<double>, 5> poles{std::complex<double>{-7.45, 6.37}, {-7.45, -6.37}, {-74.5, 0},
                                            {-74.5, 0}, {-74.5, 0}};
  std::array<double, 5> K{-2.27, 6.45, 0.0014, 19.8, 230.7};
  std::array<double, 5> K1{-0.0035, 0.0098, 0.21, 785.33, 2608.34};
};

struct DesignOptions : cli::CommonOptions {  // --params, --preset
  idl::JsonOutput json;  ///< --json [FILE]
};

template <int R, int C>
json matrix_json(const Eigen::Matrix<double, R, C>& M) {
  json rows = json::array();
  for (int i = 0; i < M.rows(); ++i) {
    json r = json::array();
    for (int j = 0; j < M.cols(); ++j) r.push_back(M(i, j));
    rows.push_back(r);
  }
  return rows;
}

json complex_list(const std::array<std::complex<double>, 5>& z) {
  json a = json::array();
  for (const auto& v : z) a.push_back({v.real(), v.imag()});
  return a;
}

template <std::size_t N>
json list(const std::array<double, N>& v) {
  json a = json::array();
  for (double x : v) a.push_back(x);
  return a;
}

std::string matrix_text(const Eigen::MatrixXd& M, const std::string& indent) {
  std::string s;
  for (int i = 0; i < M.rows(); ++i) {
    s += indent + "[";
    for (int j = 0; j < M.cols(); ++j) s += fmt::format(" {:>13.6g}", M(i, j));
    s += " ]\n";
  }
  return s;
}

std::string diff_text(double qcar, std::optional<double> paper) {
  if (!paper) return "";
  if (*paper == 0) return "";
  return fmt::format("{:+.2f} %", 100.0 * (qcar - *paper) / std::abs(*paper));
}

std::string complex_text(std::complex<double> z) {
  if (z.imag() == 0) return fmt::format("{:.6g}", z.real());
  return fmt::format("{:.6g} {} {:.6g}j", z.real(), z.imag() < 0 ? '-' : '+', std::abs(z.imag()));
}

// Largest relative difference between |sI - (A - BK)| and the desired polynomial.
double closed_loop_poly_error(const controller::PaDesign& d) {
  const Eigen::Matrix<double, 1, 5> K = Eigen::Map<const Eigen::Matrix<double, 1, 5>>(d.K.data());
  const auto cl = controller::characteristic_polynomial(d.A - d.B * K);
  double err = 0;
  for (int i = 0; i < 5; ++i) err = std::max(err, std::abs(cl[i] - d.desired_poly[i]) / std::abs(d.desired_poly[i]));
  return err;
}

void print_text(const controller::PaDesign& d, const config::Params& p, const std::string& preset) {
  const PaperAppendix paper;
  const auto& pa = p.pole_assignment;
  std::string o;
  o += fmt::format("qcar design: pole assignment, the paper's appendix step by step\n");
  o += fmt::format("preset: {} (parameters: {}{})\n", preset, p.source,
                   d.paper_design_set ? "; [paper_design] kt, V and B[3] substituted" : "");
  if (!d.paper_design_set)
    o += "note: the paper's printed values come from the [paper_design] set (--preset paper-design);\n"
         "      on the table set the polynomial, |Mc| and K differ (convention 12).\n";
  o += "\nLinear model (eq. 35), x = [Xb', Xw', Fhyd, Xb - Xw, Xw - Xr]\n  A =\n" + matrix_text(d.A, "    ");
  o += "  B^T =\n" + matrix_text(d.B.transpose(), "    ");

  o += "\nStep I - controllability (eqs. 40-41): Mc = [B AB A^2B A^3B A^4B] =\n" + matrix_text(d.Mc, "    ");
  o += fmt::format("  rank Mc = {} (paper {}), equilibrated singular value ratio {:.3g}\n", d.controllability_rank,
                   paper.rank, d.controllability_sv_ratio);
  o += fmt::format("  |Mc|    = {:.5g} (paper {:.5g}, {})\n", d.controllability_det, paper.det,
                   diff_text(d.controllability_det, paper.det));

  o += "\nStep II - |sI - A| = a0 + a1 s + ... + a4 s^4 + s^5 (eq. 42)\n";
  o += fmt::format("  {:<6} {:>16} {:>16} {:>9}\n", "", "qcar", "paper", "diff");
  for (int i = 0; i < 6; ++i) {
    const std::optional<double> pv = i < 5 ? paper.a[i] : std::optional<double>{1.0};
    o += fmt::format("  a{:<5} {:>16.8g} {:>16} {:>9}\n", i, d.open_loop_poly[i],
                     pv ? fmt::format("{:.8g}", *pv) : (i == 0 ? "0 (no s^0)" : "-"),
                     diff_text(d.open_loop_poly[i], pv));
  }

  o += "\nStep III - T = Mc W (eqs. 43-44)\n  W =\n" + matrix_text(d.W, "    ") + "  T =\n" +
       matrix_text(d.T, "    ");

  const double wn = 2 * M_PI * pa.natural_frequency;
  o += fmt::format(
      "\nStep IV - desired poles (eqs. 45-47): xi = {}, wn = {} Hz = {:.6g} rad/s, sigma = {:.6g}, wd = {:.6g}, "
      "fast poles at -{} sigma\n",
      pa.damping_ratio, pa.natural_frequency, wn, pa.damping_ratio * wn,
      wn * std::sqrt(1 - pa.damping_ratio * pa.damping_ratio), pa.fast_pole_factor);
  for (int i = 0; i < 5; ++i)
    o += fmt::format("  mu{} = {:<24} (paper {})\n", i + 1, complex_text(d.desired_poles[i]),
                     complex_text(paper.poles[i]));

  o += "\nStep V - desired polynomial (eq. 48): alpha0 + alpha1 s + ... + s^5\n";
  o += fmt::format("  {:<6} {:>16} {:>16} {:>9}\n", "", "qcar", "paper", "diff");
  for (int i = 0; i < 6; ++i) {
    const std::optional<double> pv = i < 5 ? std::optional<double>{paper.alpha[i]} : 1.0;
    o += fmt::format("  alpha{:<1} {:>16.8g} {:>16.8g} {:>9}\n", i, d.desired_poly[i], *pv,
                     diff_text(d.desired_poly[i], pv));
  }

  o += "\nStep VI - K = [alpha_i - a_i] T^-1 (eqs. 51-53), K1 = N^-1 K K2 (eq. 54)\n";
  o += fmt::format("  {:<12} {:>13} {:>13} {:>13} {:>9} {:>13} {:>13} {:>9}\n", "state", "K", "K Ackermann",
                   "K paper", "diff", "K1", "K1 paper", "diff");
  const std::array<const char*, 5> names{"Xb'", "Xw'", "Fhyd", "Xb - Xw", "Xw - Xr"};
  for (int i = 0; i < 5; ++i)
    o += fmt::format("  {:<12} {:>13.6g} {:>13.6g} {:>13.6g} {:>9} {:>13.6g} {:>13.6g} {:>9}\n", names[i], d.K[i],
                     d.K_ackermann[i], paper.K[i], diff_text(d.K[i], paper.K[i]), d.K1[i], paper.K1[i],
                     diff_text(d.K1[i], paper.K1[i]));
  o += "  closed-loop poles eig(A - BK) (eq. 38):\n";
  for (int i = 0; i < 5; ++i)
    o += fmt::format("    {:<28} (desired {})\n", complex_text(d.closed_loop_poles[i]),
                     complex_text(d.desired_poles[i]));
  const double err = closed_loop_poly_error(d);
  o += fmt::format(
      "  |sI - A + BK| matches the desired polynomial to {:.1e} (largest relative coefficient error);\n"
      "  a triple pole is split by rounding by about eps^(1/3), hence the small spread of mu3..mu5.\n",
      err);
  std::cout << o;
}

json design_json(const controller::PaDesign& d, const config::Params& p, const std::string& preset) {
  const PaperAppendix paper;
  json pa_json = json::array();
  for (const auto& v : paper.a) pa_json.push_back(v ? json(*v) : json(0.0));
  pa_json.push_back(1.0);
  json alpha_paper = list(paper.alpha);
  alpha_paper.push_back(1.0);
  return {{"preset", preset},
          {"params_source", p.source},
          {"paper_design_set", d.paper_design_set},
          {"design",
           {{"damping_ratio", p.pole_assignment.damping_ratio},
            {"natural_frequency_hz", p.pole_assignment.natural_frequency},
            {"fast_pole_factor", p.pole_assignment.fast_pole_factor}}},
          {"A", matrix_json(d.A)},
          {"B", matrix_json(Eigen::Matrix<double, 5, 1>(d.B))},
          {"Mc", matrix_json(d.Mc)},
          {"controllability_rank", d.controllability_rank},
          {"controllability_det", d.controllability_det},
          {"controllability_sv_ratio", d.controllability_sv_ratio},
          {"open_loop_poly", list(d.open_loop_poly)},
          {"W", matrix_json(d.W)},
          {"T", matrix_json(d.T)},
          {"desired_poles", complex_list(d.desired_poles)},
          {"desired_poly", list(d.desired_poly)},
          {"K", list(d.K)},
          {"K_ackermann", list(d.K_ackermann)},
          {"K1", list(d.K1)},
          {"closed_loop_poles", complex_list(d.closed_loop_poles)},
          {"closed_loop_poly_rel_error", closed_loop_poly_error(d)},
          {"paper",
           {{"controllability_det", paper.det},
            {"controllability_rank", paper.rank},
            {"open_loop_poly", pa_json},
            {"desired_poly", alpha_paper},
            {"desired_poles", complex_list(paper.poles)},
            {"K", list(paper.K)},
            {"K1", list(paper.K1)}}}};
}

void run_design(const DesignOptions& opt) {
  const config::Params p = cli::load_params(opt.params, opt.preset);  // UsageError on a bad file/preset
  const controller::PaDesign d = controller::design_pole_assignment(p);
  if (opt.json.on)
    opt.json.write(design_json(d, p, opt.preset).dump(2));
  else
    print_text(d, p, opt.preset);
}

}  // namespace

void add_design_command(CLI::App& app) {
  auto opt = std::make_shared<DesignOptions>();
  CLI::App* sub = app.add_subcommand(
      "design", "Pole-assignment design of the paper's appendix: every intermediate (eqs. 40-54)");
  cli::add_common_options(*sub, *opt, cli::kParams | cli::kPreset);
  idl::add_json_option(*sub, opt->json, "the design");
  sub->callback([opt] { run_design(*opt); });
}

}  // namespace qcar::app
