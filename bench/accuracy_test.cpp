// The benchmark's tolerances are honest: on the benchmark scenario the
// default [simulation] tolerances keep Xb and Xw within 1e-6 m of a
// tight-tolerance run (CVODE BDF, rtol = 1e-10), with every integrator, and
// the default integrator does so on other roads too.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cctype>
#include <cstdio>
#include <string>
#include <tuple>
#include <string>
#include <tuple>

#include "qcar/config/load.h"
#include "scenario.h"

namespace qcar {
namespace {

struct Trace {
  std::vector<double> xb, xw;
  long events = 0;
};

Trace trace(config::Params p, plant::Mode mode, bool pa, bool tight, const char* method = nullptr,
            const char* road_spec = "iso:D:100:1") {
  if (method) p.simulation.method = method;
  if (tight) {
    p.simulation.method = "bdf";
    // CVODE at tight tolerances, also for a linear rig (whose default is
    // its exact discrete-time solution): the two are checked against each other.
    p.simulation.rtol = 1e-10;
    p.simulation.atol_position = 1e-13;
    p.simulation.exact_linear = false;
  }
  auto src = road::make_road(road::RoadSpec::parse(road_spec), p, 1000.0);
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

/// The active rig with the general friction model, integrated by each
/// method at the default tolerances, against CVODE BDF at rtol = 1e-10.
class ActiveAccuracy
    : public ::testing::TestWithParam<std::tuple<const char*, bool, const char*>> {};

TEST_P(ActiveAccuracy, GeneralFrictionWithinOneMicrometreOfTightRun) {
  const auto [method, pa, road_spec] = GetParam();
  auto p = config::reference_params();
  p.friction.model = config::FrictionModel::General;
  const auto d = trace(p, plant::Mode::Active, pa, false, method, road_spec);
  const auto t = trace(p, plant::Mode::Active, pa, true, nullptr, road_spec);
  ASSERT_EQ(d.xb.size(), t.xb.size());
  EXPECT_GT(d.events, 0);  // the friction phases are exercised
  EXPECT_LT(max_diff(d.xb, t.xb), 1e-6);
  EXPECT_LT(max_diff(d.xw, t.xw), 1e-6);
  std::printf("%s %s %s: max |dXb| = %.3g m, max |dXw| = %.3g m, events %ld (tight run %ld)\n",
              method ? method : p.simulation.method.c_str(), pa ? "PA" : "open loop", road_spec,
              max_diff(d.xb, t.xb), max_diff(d.xw, t.xw), d.events, t.events);
}

std::string name(const char* s) {
  std::string n;
  for (const char* c = s; *c; ++c) n += std::isalnum(static_cast<unsigned char>(*c)) ? *c : '_';
  return n;
}

auto param_name = [](const auto& info) {
  const char* m = std::get<0>(info.param);
  return std::string(m ? m : "default") + (std::get<1>(info.param) ? "_PA_" : "_OpenLoop_") +
         name(std::get<2>(info.param));
};

// Each integrator on the benchmark road, closed and open loop.
INSTANTIATE_TEST_SUITE_P(Methods, ActiveAccuracy,
                         ::testing::Combine(::testing::Values("bdf", "adams", "erk"), ::testing::Bool(),
                                            ::testing::Values("iso:D:100:1")),
                         param_name);
// The default integrator on other roads: a rougher and faster one, a smooth
// slow one, another seed, and the paper's step input.
INSTANTIATE_TEST_SUITE_P(Roads, ActiveAccuracy,
                         ::testing::Combine(::testing::Values(nullptr), ::testing::Values(true),
                                            ::testing::Values("iso:E:150:4", "iso:C:50:3",
                                                              "iso:D:100:2", "step")),
                         param_name);

}  // namespace
}  // namespace qcar
