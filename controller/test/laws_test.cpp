// The LQR (DARE on the sampled eq. 35 model), skyhook and groundhook laws,
// their configs and make_law's law specs.
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "qcar/config/load.h"
#include "qcar/controller/hook_laws.h"
#include "qcar/controller/law.h"
#include "qcar/controller/lqr.h"
#include "qcar/plant/linear_model.h"

namespace {

namespace qc = qcar::controller;
using M5 = Eigen::Matrix<double, 5, 5>;
using V5 = Eigen::Matrix<double, 5, 1>;

std::string write_file(const std::string& name, const std::string& text) {
  const auto p = std::filesystem::temp_directory_path() / ("qcar_laws_test_" + std::to_string(getpid()) + "_" + name);
  std::ofstream(p) << text;
  return p.string();
}

template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no exception)";
}

// exp(M) by its Taylor series with scaling and squaring: independent of Eigen's Pade.
Eigen::Matrix<double, 6, 6> exp_series(const Eigen::Matrix<double, 6, 6>& M) {
  int s = 0;
  while (M.norm() / std::pow(2.0, s) > 0.1) ++s;
  const Eigen::Matrix<double, 6, 6> X = M / std::pow(2.0, s);
  Eigen::Matrix<double, 6, 6> term = Eigen::Matrix<double, 6, 6>::Identity(), sum = term;
  for (int k = 1; k < 30; ++k) {
    term = term * X / k;
    sum += term;
  }
  for (int i = 0; i < s; ++i) sum = sum * sum;
  return sum;
}

TEST(Lqr, ZeroOrderHoldDiscretisationMatchesTheSeries) {
  const auto m = qcar::plant::active_linear_model(qcar::config::reference_params());
  const double h = 1e-3;
  const auto [Ad, Bd] = qc::discretize_zoh(m.A, m.B, h);
  Eigen::Matrix<double, 6, 6> M = Eigen::Matrix<double, 6, 6>::Zero();
  M.topLeftCorner<5, 5>() = m.A * h;
  M.topRightCorner<5, 1>() = m.B * h;
  const auto E = exp_series(M);
  EXPECT_LT((Ad - E.topLeftCorner<5, 5>()).norm(), 1e-10 * Ad.norm());
  EXPECT_LT((Bd - E.topRightCorner<5, 1>()).norm(), 1e-10 * Bd.norm());
}

/// J = sum_k x_k' Q x_k + r u_k^2 of the sampled loop from x0, simulated.
double simulated_cost(const qc::LqrDesign& d, const qc::LqrWeights& w, const std::array<double, 5>& K, const V5& x0) {
  V5 x = x0;
  double J = 0;
  for (int k = 0; k < 200000; ++k) {
    double u = 0;
    for (int i = 0; i < 5; ++i) u -= K[i] * x(i);
    for (int i = 0; i < 5; ++i) J += w.q[i] * x(i) * x(i);
    J += w.r * u * u;
    x = d.Ad * x + d.Bd * u;
  }
  return J;
}

TEST(Lqr, GainsMinimiseTheSimulatedCostAndXIsItsValue) {
  const auto p = qcar::config::reference_params();
  const auto m = qcar::plant::active_linear_model(p);
  const qc::LqrWeights w;
  const qc::LqrDesign d = qc::design_lqr(m.A, m.B, 1.0 / p.simulation.control_rate, w);
  EXPECT_LT(d.residual, 1e-9);
  for (const auto& z : d.closed_loop_poles) EXPECT_LT(std::abs(z), 1.0);
  // An initial suspension deflection of 1 cm and a body velocity of 0.1 m/s.
  V5 x0;
  x0 << 0.1, 0.0, 0.0, 0.01, 0.0;
  const double J = simulated_cost(d, w, d.K, x0);
  EXPECT_NEAR(J, x0.dot(d.X * x0), 1e-6 * J);
  // Any other gain costs more: each gain 2 % up or down.
  for (int i = 0; i < 5; ++i)
    for (double f : {0.98, 1.02}) {
      auto K = d.K;
      K[i] *= f;
      EXPECT_GT(simulated_cost(d, w, K, x0), J) << "gain " << i << " x " << f;
    }
}

TEST(Lqr, LawIsMinusKxLimitedAndWeightsComeFromTheConfig) {
  qc::LqrLaw law({1.0, 2.0, 0.001, 30.0, 400.0}, 5.0);
  qc::Measurement m;
  m.vb = 0.1;
  m.vw = -0.2;
  m.fhyd = 100;
  m.xb = 0.01;
  m.xw = 0.004;
  m.xr = 0.003;
  EXPECT_NEAR(law.update(m).ua, -(0.1 - 0.4 + 0.1 + 30 * 0.006 + 400 * 0.001), 1e-15);
  m.xb = 1.0;
  EXPECT_EQ(law.update(m).ua, -5.0);
  EXPECT_EQ(law.name(), "lqr");

  const auto p = qcar::config::reference_params();
  auto def = qc::make_law("lqr", p);
  const auto k_def = dynamic_cast<qc::LqrLaw&>(*def).gains();
  const std::string cfg = write_file("lqr.toml", "r = 0.4\nq_vb = 400\n");
  auto heavy = qc::make_law("lqr@" + cfg, p);
  const auto k_heavy = dynamic_cast<qc::LqrLaw&>(*heavy).gains();
  // A 10x dearer command: smaller gains.
  EXPECT_LT(std::abs(k_heavy[3]), std::abs(k_def[3]));
  EXPECT_NE(k_heavy, k_def);

  const std::string bad = write_file("lqr-bad.toml", "q_vb = 1\nq_bogus = 3\n");
  EXPECT_NE(error_of([&] { qc::make_law("lqr", p, bad); }).find("unknown key 'q_bogus'"), std::string::npos);
  EXPECT_NE(error_of([&] { qc::make_law("lqr", p, bad); }).find(bad), std::string::npos);
  const std::string str = write_file("lqr-str.toml", "r = \"big\"\n");
  EXPECT_NE(error_of([&] { qc::make_law("lqr", p, str); }).find("key 'r': must be a number"), std::string::npos);
  const std::string neg = write_file("lqr-neg.toml", "r = -1\n");
  EXPECT_NE(error_of([&] { qc::make_law("lqr", p, neg); }).find("key 'r'"), std::string::npos);
  EXPECT_NE(error_of([&] { qc::make_law("lqr", p, "/nonexistent/lqr.toml"); }).find("/nonexistent/lqr.toml"),
            std::string::npos);
  EXPECT_THROW(qc::make_law("pa", p, cfg), std::invalid_argument);  // pa takes no config
}

TEST(Hook, SkyhookAndGroundhookFollowTheirEquations) {
  const auto p = qcar::config::reference_params();
  const auto lm = qcar::plant::active_linear_model(p);
  const double ca = std::cos(p.actuator.angle * std::numbers::pi / 180.0);
  const double gf = 2 * std::numbers::pi * 15.0 / lm.B(2);
  const double ks = p.passive.spring_stiffness;
  qc::Measurement m;
  m.vb = 0.2;
  m.vw = -0.5;
  m.fhyd = 30;
  m.xb = 0.002;
  m.xw = 0.001;
  const std::string cfg = write_file("sky.toml", "c_sky = 2000\n");
  auto sky = qc::make_law("skyhook", p, cfg);
  EXPECT_EQ(sky->name(), "skyhook");
  const double want_sky = gf * ((-2000 * 0.2 - ks * 0.001) / ca - 30);
  EXPECT_NEAR(sky->update(m).ua, std::clamp(want_sky, -p.servovalve.voltage_limit, p.servovalve.voltage_limit), 1e-12);
  const std::string gcfg = write_file("gnd.toml", "c_gnd = 1500\nk_s = 10000\n");
  auto gnd = qc::make_law("groundhook", p, gcfg);
  const double want_gnd = gf * ((1500 * -0.5 - 10000 * 0.001) / ca - 30);
  EXPECT_NEAR(gnd->update(m).ua, std::clamp(want_gnd, -p.servovalve.voltage_limit, p.servovalve.voltage_limit), 1e-12);
  // The default c_sky is 2 zeta sqrt(ks Mb), zeta = 0.7.
  const auto& g = dynamic_cast<qc::HookLaw&>(*qc::make_law("skyhook", p)).gains();
  EXPECT_DOUBLE_EQ(g.c_sky, 1.4 * std::sqrt(ks * p.passive.body_mass));
  EXPECT_EQ(g.c_gnd, 0.0);
  // A groundhook key in a skyhook config is refused by name.
  EXPECT_NE(error_of([&] { qc::make_law("skyhook", p, gcfg); }).find("unknown key 'c_gnd'"), std::string::npos);
}

TEST(MakeLaw, SpecsCarryTheConfigAndUnknownNamesAreRefused) {
  EXPECT_EQ(qc::split_law_spec("lqr@w.toml"), (std::pair<std::string, std::string>{"lqr", "w.toml"}));
  EXPECT_EQ(qc::split_law_spec("plugin:/a@b/x.so@/c/d.toml"),
            (std::pair<std::string, std::string>{"plugin:/a@b/x.so", "/c/d.toml"}));
  EXPECT_EQ(qc::split_law_spec("plugin:/a@b/x.so"), (std::pair<std::string, std::string>{"plugin:/a@b/x.so", ""}));
  EXPECT_EQ(qc::law_spec("pa", ""), "pa");
  EXPECT_EQ(qc::law_spec("lqr", "w.toml"), "lqr@w.toml");
  for (const char* ok : {"pa", "passive", "lqr", "skyhook", "groundhook", "plugin:x.so"})
    EXPECT_EQ(qc::law_name_error(ok), "") << ok;
  EXPECT_NE(qc::law_name_error("plugin:"), "");
  EXPECT_NE(qc::law_name_error("sky"), "");
}

}  // namespace
