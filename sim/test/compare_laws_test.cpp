// ISO 2631-1 Wk weighting (against the standard's Table 3) and the figures
// of `qcar compare-laws`.
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "qcar/config/load.h"
#include "qcar/sim/closed_loop.h"
#include "qcar/sim/compare_laws.h"
#include "qcar/sim/iso2631.h"

namespace {

TEST(Iso2631, WkMatchesTheStandardsTable) {
  // ISO 2631-1:1997 Table 3, Wk x 1000 at the one-third-octave bands.
  const std::pair<double, double> table[] = {{0.5, 418},  {1, 482},   {2, 531},    {4, 967},    {5, 1039}, {6.3, 1054},
                                             {8, 1036},   {10, 988},  {16, 768},   {31.5, 405}, {63, 186}};
  for (const auto& [f, w] : table) EXPECT_NEAR(1000 * qcar::sim::wk_gain(f), w, 1.0) << f << " Hz";
}

TEST(Iso2631, DigitalFilterHasTheWeightingsGainOnSines) {
  const double fs = 1000;
  for (double f : {1.0, 4.0, 8.0, 16.0, 31.5}) {
    std::vector<double> x;
    for (int k = 0; k < 40000; ++k) x.push_back(std::sin(2 * std::numbers::pi * f * k / fs));
    const auto y = qcar::sim::wk_filter(x, fs);
    double sx = 0, sy = 0;
    for (std::size_t k = 20000; k < x.size(); ++k) {  // after the transient
      sx += x[k] * x[k];
      sy += y[k] * y[k];
    }
    EXPECT_NEAR(std::sqrt(sy / sx), qcar::sim::wk_gain(f), 0.01 * qcar::sim::wk_gain(f)) << f << " Hz";
  }
  EXPECT_THROW(qcar::sim::wk_filter({1.0}, 200), std::invalid_argument);
}

TEST(CompareLaws, FiguresAreThoseOfTheInProcessRuns) {
  qcar::sim::CompareSpec spec;
  spec.params = qcar::config::reference_params();
  spec.road = qcar::road::RoadSpec::parse("step");
  spec.duration = 1.5;
  spec.laws = {"passive", "pa", "skyhook"};
  const auto figs = qcar::sim::compare_laws(spec);
  ASSERT_EQ(figs.size(), 3u);
  for (std::size_t i = 0; i < figs.size(); ++i) {
    qcar::sim::ClosedLoopScenario sc;
    sc.params = spec.params;
    sc.road = spec.road;
    sc.duration = spec.duration;
    sc.controller = spec.laws[i];
    const auto m = qcar::sim::metrics(qcar::sim::run_closed_loop(sc));
    EXPECT_EQ(figs[i].name, spec.laws[i]);
    EXPECT_DOUBLE_EQ(figs[i].ab_rms, m.ab_rms);
    EXPECT_DOUBLE_EQ(figs[i].susp_rms, m.susp_rms);
    EXPECT_DOUBLE_EQ(figs[i].susp_max, std::max(std::abs(m.susp_max), std::abs(m.susp_min)));
    EXPECT_NEAR(figs[i].tyre_load_rms, spec.params.passive.tyre_stiffness * m.tyre_rms, 1e-12 * figs[i].tyre_load_rms);
    EXPECT_TRUE(figs[i].wk);
    EXPECT_GT(figs[i].aw_rms, 0);
    EXPECT_LT(figs[i].aw_rms, figs[i].ab_rms * 1.06);  // |Wk| <= 1.054 everywhere
    EXPECT_GT(figs[i].vdv, 0);
  }
  // The laws are told apart: the active laws move the valve, the passive one does not.
  EXPECT_EQ(figs[0].ua_max, 0.0);
  EXPECT_GT(figs[1].ua_max, 0.0);
  EXPECT_NE(figs[1].ab_rms, figs[2].ab_rms);
}

}  // namespace
