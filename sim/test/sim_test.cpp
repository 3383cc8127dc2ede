#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <unistd.h>

#include "qcar/config/load.h"
#include "qcar/sim/closed_loop.h"
#include "qcar/sim/open_loop.h"

using namespace qcar;

namespace {
sim::ClosedLoopScenario scenario(plant::Mode mode, const std::string& law, const std::string& road, double T) {
  sim::ClosedLoopScenario sc;
  sc.params = config::reference_params();
  sc.mode = mode;
  sc.controller = law;
  sc.road = road::RoadSpec::parse(road);
  sc.duration = T;
  return sc;
}
}  // namespace

TEST(ClosedLoop, RunsAreBitIdentical) {
  auto sc = scenario(plant::Mode::Active, "pa", "iso:D:100:3", 1.0);
  auto a = sim::run_closed_loop(sc);
  auto b = sim::run_closed_loop(sc);
  ASSERT_EQ(a.samples.size(), 1001u);
  ASSERT_EQ(a.samples.size(), b.samples.size());
  for (std::size_t k = 0; k < a.samples.size(); ++k) {
    ASSERT_EQ(a.samples[k].state.xb, b.samples[k].state.xb) << k;
    ASSERT_EQ(a.samples[k].ua, b.samples[k].ua) << k;
  }
}

TEST(ClosedLoop, SamplesAtControlPeriod) {
  auto r = sim::run_closed_loop(scenario(plant::Mode::Passive, "passive", "step", 0.5));
  ASSERT_EQ(r.samples.size(), 501u);
  for (std::size_t k = 0; k < r.samples.size(); ++k)
    EXPECT_NEAR(r.samples[k].state.t, static_cast<double>(k) / 1000.0, 1e-12);
}

TEST(ClosedLoop, PaReducesBodyAccelerationOnTheStepAndAgainstTheValveAtNull) {
  // The step input: PA active well below passive (Table III's direction).
  auto ps = sim::metrics(sim::run_closed_loop(scenario(plant::Mode::Passive, "passive", "step", 8.0)));
  auto as = sim::metrics(sim::run_closed_loop(scenario(plant::Mode::Active, "pa", "step", 8.0)));
  EXPECT_LT(-as.ab_min, -ps.ab_min);
  EXPECT_LT(as.ab_max, ps.ab_max);
  // On a rough road the active rig with its valve at null is a stiff oil
  // column (2 beta Ac^2 / V >> ks); PA control must do far better than that.
  auto null = sim::metrics(sim::run_closed_loop(scenario(plant::Mode::Active, "passive", "iso:D:100:1", 3.0)));
  auto pa = sim::metrics(sim::run_closed_loop(scenario(plant::Mode::Active, "pa", "iso:D:100:1", 3.0)));
  EXPECT_LT(pa.ab_rms, 0.5 * null.ab_rms);
  EXPECT_GT(pa.ab_rms, 0.0);
}

TEST(ClosedLoop, PaBeatsPassiveOnRandomRoadWithThePaperDesignPlant) {
  // On the plant the gains were designed for (the [paper_design] set), PA
  // lowers RMS body acceleration on a random road, as the paper's Fig. 18.
  auto sp = scenario(plant::Mode::Passive, "passive", "iso:D:100:1", 8.0);
  sp.params = config::apply_preset(sp.params, config::Preset::PaperDesign);
  auto sa = sp;
  sa.mode = plant::Mode::Active;
  sa.controller = "pa";
  EXPECT_LT(sim::metrics(sim::run_closed_loop(sa)).ab_rms, sim::metrics(sim::run_closed_loop(sp)).ab_rms);
}

TEST(OpenLoop, ResimulatingARunReproducesIt) {
  // A closed-loop run written as a measured file (ua held, zoh) and driven
  // back through the model open loop gives the same body and wheel motion:
  // only the road's interpolation slopes differ (centred differences vs the
  // generator's exact Xr').
  auto r = sim::run_closed_loop(scenario(plant::Mode::Active, "pa", "step", 3.0));
  auto measured = sim::to_measured(r, "test");
  const std::string path = "/tmp/qcar_sim_test_" + std::to_string(::getpid()) + ".csv";
  recorder::write_measured_csv(path, measured);
  auto back = recorder::read_measured_csv(path);
  std::remove(path.c_str());
  EXPECT_EQ(back.input_hold, recorder::InputHold::Zoh);
  auto re = sim::simulate_inputs(config::reference_params(), plant::Mode::Active, back);
  ASSERT_EQ(re.rows(), measured.rows());
  double max_err = 0, max_xb = 0;
  for (std::size_t i = 0; i < re.rows(); ++i) {
    max_err = std::max(max_err, std::abs(re.col("xb")[i] - measured.col("xb")[i]));
    max_xb = std::max(max_xb, std::abs(measured.col("xb")[i]));
  }
  EXPECT_GT(max_xb, 0.01);
  EXPECT_LT(max_err, 1e-4 * max_xb + 1e-7);
  EXPECT_DOUBLE_EQ(re.col("t").back(), measured.col("t").back());
}

TEST(OpenLoop, ActiveModeNeedsUa) {
  auto r = sim::run_closed_loop(scenario(plant::Mode::Passive, "passive", "step", 0.5));
  auto measured = sim::to_measured(r, "test");
  EXPECT_THROW(sim::simulate_inputs(config::reference_params(), plant::Mode::Active, measured), recorder::FormatError);
}
