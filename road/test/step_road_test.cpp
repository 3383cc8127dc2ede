// Step/ramp road (section 2.1): demand profile, filter + PI tracking,
// exact per-sample integration against an independent fine RK4.
#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "qcar/config/load.h"
#include "qcar/road/road.h"

namespace {

using qcar::road::RoadSample;
using qcar::road::RoadSpec;

std::vector<RoadSample> run(const qcar::config::Params& p, double rate, std::size_t n) {
  auto road = qcar::road::make_road(RoadSpec::parse("step"), p, rate);
  std::vector<RoadSample> out;
  for (std::size_t k = 0; k < n; ++k) out.push_back(road->next());
  return out;
}

// Independent reference: classical RK4 with `sub` substeps per sample.
std::vector<double> rk4_reference(const qcar::config::StepRoad& s, double rate, std::size_t n, int sub) {
  auto f = [&](double u, const std::array<double, 3>& x) {
    return std::array<double, 3>{(u - x[0]) / s.filter_time_constant, x[0] - x[2],
                                 s.pi_proportional * (x[0] - x[2]) + s.pi_integral * x[1]};
  };
  std::array<double, 3> x{0, 0, 0};
  std::vector<double> xr;
  const double h = 1.0 / rate / sub;
  for (std::size_t k = 0; k < n; ++k) {
    xr.push_back(x[2]);
    for (int j = 0; j < sub; ++j) {
      // Substep boundaries are exact decimal times, so the profile's breakpoints
      // (chosen on them) fall between substeps; within one the demand is linear:
      // u(t0+) and u(t0 + h/2), and the left limit 2 u(mid) - u(t0) at the end.
      const double t = static_cast<double>(k * sub + j) / (rate * sub);
      const double u0 = qcar::road::step_demand(s, t);
      const double um = qcar::road::step_demand(s, static_cast<double>(2 * (k * sub + j) + 1) / (2 * rate * sub));
      const double u1 = 2 * um - u0;
      auto add = [](const std::array<double, 3>& a, const std::array<double, 3>& b, double c) {
        return std::array<double, 3>{a[0] + c * b[0], a[1] + c * b[1], a[2] + c * b[2]};
      };
      const auto k1 = f(u0, x);
      const auto k2 = f(um, add(x, k1, h / 2));
      const auto k3 = f(um, add(x, k2, h / 2));
      const auto k4 = f(u1, add(x, k3, h));
      for (int i = 0; i < 3; ++i) x[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    }
  }
  return xr;
}

TEST(StepRoad, DemandFollowsDefaultProfile) {
  const auto p = qcar::config::reference_params();
  const auto& s = p.step_road;
  const double a = s.amplitude;
  EXPECT_EQ(qcar::road::step_demand(s, 0.0), 0.0);
  EXPECT_EQ(qcar::road::step_demand(s, 0.999), 0.0);
  EXPECT_EQ(qcar::road::step_demand(s, 1.0), a);
  EXPECT_EQ(qcar::road::step_demand(s, 5.9), a);
  EXPECT_EQ(qcar::road::step_demand(s, 6.0), -a);
  EXPECT_EQ(qcar::road::step_demand(s, 11.0), 0.0);
  EXPECT_EQ(qcar::road::step_demand(s, 100.0), 0.0);
}

TEST(StepRoad, DemandRampsLinearly) {
  auto s = qcar::config::reference_params().step_road;
  s.profile = {{1.0, 1.0, 0.5}, {3.0, -1.0, 2.0}, {4.0, 0.5, 0.0}};
  const double a = s.amplitude;
  EXPECT_NEAR(qcar::road::step_demand(s, 1.25), 0.5 * a, 1e-15);
  EXPECT_NEAR(qcar::road::step_demand(s, 1.5), a, 1e-15);
  EXPECT_NEAR(qcar::road::step_demand(s, 2.0), a, 1e-15);
  EXPECT_NEAR(qcar::road::step_demand(s, 3.5), 0.5 * a, 1e-15);  // a quarter of the way from +a to -a
  // A later segment interrupts the ramp: from 4 s the demand is 0.5 a.
  EXPECT_NEAR(qcar::road::step_demand(s, 4.0), 0.5 * a, 1e-15);
  EXPECT_NEAR(qcar::road::step_demand(s, 6.0), 0.5 * a, 1e-15);
}

TEST(StepRoad, ReachesAndSettlesAtPlusMinusAmplitude) {
  const auto p = qcar::config::reference_params();
  const double rate = 1000.0, a = p.step_road.amplitude;
  auto road = qcar::road::make_road(RoadSpec::parse("step"), p, rate);
  EXPECT_DOUBLE_EQ(road->duration(), p.step_road.duration);
  EXPECT_DOUBLE_EQ(road->rate(), rate);
  const auto xs = run(p, rate, static_cast<std::size_t>(p.step_road.duration * rate) + 1);
  EXPECT_EQ(xs[0].xr, 0.0);
  EXPECT_EQ(xs[999].xr, 0.0);  // at rest until the first step at 1 s
  EXPECT_EQ(xs[1234].index, 1234u);
  EXPECT_DOUBLE_EQ(xs[1234].t, 1.234);
  EXPECT_NEAR(xs[5999].xr, a, 1e-5 * a);
  EXPECT_NEAR(xs[10999].xr, -a, 1e-5 * a);
  EXPECT_NEAR(xs.back().xr, 0.0, 1e-5 * a);
  EXPECT_NEAR(xs[5999].vr, 0.0, 1e-4);
  double peak = 0;
  for (const auto& s : xs) peak = std::max(peak, std::abs(s.xr));
  EXPECT_GT(peak, (1 - 1e-5) * a);
  EXPECT_LT(peak, 1.05 * a);  // little or no overshoot
  // Smoothed by the filter: halfway after about tau ln 2 (plus the PI lag).
  const auto half = std::find_if(xs.begin() + 1000, xs.end(), [&](const RoadSample& s) { return s.xr > a / 2; });
  const double t_half = half->t - 1.0;
  EXPECT_GT(t_half, p.step_road.filter_time_constant * std::log(2.0));
  EXPECT_LT(t_half, 2 * p.step_road.filter_time_constant);
}

TEST(StepRoad, ExactDiscretisationMatchesFineRk4) {
  auto p = qcar::config::reference_params();
  // Breakpoints inside sample intervals too (0.2505 s, 0.7505 s, 1.3337 s).
  p.step_road.profile = {{0.2505, 1.0, 0.5}, {1.3337, -1.0, 0.0}, {2.0, 0.0, 0.25}};
  const double rate = 1000.0;
  const std::size_t n = 3000;
  const auto xs = run(p, rate, n);
  const auto ref = rk4_reference(p.step_road, rate, n, 50);
  double err = 0;
  for (std::size_t k = 0; k < n; ++k) err = std::max(err, std::abs(xs[k].xr - ref[k]));
  EXPECT_LT(err, 1e-10 * p.step_road.amplitude);
}

TEST(StepRoad, VelocityIsTheDerivativeOfDisplacement) {
  const auto p = qcar::config::reference_params();
  const double rate = 1000.0, h = 1.0 / rate;
  const auto xs = run(p, rate, 8000);
  double vmax = 0, err = 0;
  for (std::size_t k = 1; k + 1 < xs.size(); ++k) {
    vmax = std::max(vmax, std::abs(xs[k].vr));
    // Skip 0.1 s after each step: Xr''' is large there (central difference error h^2/6 Xr''').
    if ((xs[k].t >= 1.0 && xs[k].t < 1.1) || (xs[k].t >= 6.0 && xs[k].t < 6.1)) continue;
    err = std::max(err, std::abs((xs[k + 1].xr - xs[k - 1].xr) / (2 * h) - xs[k].vr));
  }
  EXPECT_GT(vmax, 0.05);
  EXPECT_LT(err, 1e-4 * vmax) << vmax;
}

TEST(StepRoad, DeterministicAndRateIndependentAtCommonTimes) {
  const auto p = qcar::config::reference_params();
  const auto a = run(p, 1000.0, 4000);
  const auto b = run(p, 1000.0, 4000);
  for (std::size_t k = 0; k < a.size(); ++k) {
    ASSERT_EQ(a[k].xr, b[k].xr);
    ASSERT_EQ(a[k].vr, b[k].vr);
  }
  const auto c = run(p, 250.0, 1000);  // same trajectory sampled 4x coarser
  for (std::size_t k = 0; k < c.size(); ++k) EXPECT_NEAR(c[k].xr, a[4 * k].xr, 1e-12);
}

TEST(StepRoad, RejectsBadRate) {
  const auto p = qcar::config::reference_params();
  EXPECT_THROW(qcar::road::make_road(RoadSpec::parse("step"), p, 0.0), std::invalid_argument);
}

}  // namespace
