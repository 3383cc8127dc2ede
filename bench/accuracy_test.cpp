// The benchmark's tolerances are honest: on the benchmark scenario the
// default [simulation] tolerances keep Xb and Xw within 1e-6 m of a
// tight-tolerance run (rtol = 1e-10).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "qcar/config/load.h"
#include "scenario.h"

namespace qcar {
namespace {

struct Trace {
  std::vector<double> xb, xw;
  long events = 0;
};

Trace trace(config::Params p, plant::Mode mode, bool pa, bool tight) {
  if (tight) {
    // CVODE at tight tolerances, also for a linear rig (whose default is
    // its exact discrete-time solution): the two are checked against each other.
    p.simulation.rtol = 1e-10;
    p.simulation.atol_position = 1e-13;
    p.simulation.exact_linear = false;
  }
  auto src = road::make_road(road::RoadSpec::parse("iso:D:100:1"), p, 1000.0);
  const auto road = bench::sample_road(*src);
  auto law = pa ? controller::make_law("pa", p) : nullptr;
  plant::Rig rig(p, mode);
  Trace tr;
  bench::run(rig, road, law.get(), [&](const plant::Rig& r) {
    tr.xb.push_back(r.state().xb);
    tr.xw.push_back(r.state().xw);
  });
  tr.events = rig.stats().root_events;
  return tr;
}

double max_diff(const std::vector<double>& a, const std::vector<double>& b) {
  double m = 0;
  for (std::size_t i = 0; i < a.size(); ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}

TEST(BenchAccuracy, PassiveWithinOneMicrometreOfTightRun) {
  const auto p = config::reference_params();
  const auto d = trace(p, plant::Mode::Passive, false, false);
  const auto t = trace(p, plant::Mode::Passive, false, true);
  ASSERT_EQ(d.xb.size(), t.xb.size());
  EXPECT_LT(max_diff(d.xb, t.xb), 1e-6);
  EXPECT_LT(max_diff(d.xw, t.xw), 1e-6);
}

TEST(BenchAccuracy, ActiveGeneralFrictionOpenLoopWithinOneMicrometreOfTightRun) {
  auto p = config::reference_params();
  p.friction.model = config::FrictionModel::General;
  const auto d = trace(p, plant::Mode::Active, false, false);
  const auto t = trace(p, plant::Mode::Active, false, true);
  ASSERT_EQ(d.xb.size(), t.xb.size());
  EXPECT_GT(d.events, 0);
  EXPECT_EQ(d.events, t.events);
  EXPECT_LT(max_diff(d.xb, t.xb), 1e-6);
  EXPECT_LT(max_diff(d.xw, t.xw), 1e-6);
}

TEST(BenchAccuracy, ActiveGeneralFrictionPAWithinOneMicrometreOfTightRun) {
  auto p = config::reference_params();
  p.friction.model = config::FrictionModel::General;
  const auto d = trace(p, plant::Mode::Active, true, false);
  const auto t = trace(p, plant::Mode::Active, true, true);
  ASSERT_EQ(d.xb.size(), t.xb.size());
  EXPECT_GT(d.events, 0);  // the friction phases are exercised
  EXPECT_EQ(d.events, t.events);
  EXPECT_LT(max_diff(d.xb, t.xb), 1e-6);
  EXPECT_LT(max_diff(d.xw, t.xw), 1e-6);
  std::printf("max |dXb| = %.3g m, max |dXw| = %.3g m, events %ld\n", max_diff(d.xb, t.xb),
              max_diff(d.xw, t.xw), d.events);
}

}  // namespace
}  // namespace qcar
