// Plant speed: simulated seconds per wall second (counter x_realtime) on the
// scenario of scenario.h - ISO 8608 class D road at 100 km/h, 1 kHz periods.
//   passive:          the passive rig (eqs. 7-8)
//   ActiveGeneralFrictionPA/<method>: the active rig with the general
//                     friction model (eq. 9) under the PA law (command held
//                     per period), integrated by ARKODE ERK (the default) or
//                     CVODE BDF
//   ActiveGeneralFrictionOpenLoop/<method>: the same, valve at null
// Default tolerances ([simulation] rtol, atol_position); bench_accuracy_test
// checks that they keep Xb, Xw within 1e-6 m of an rtol = 1e-10 run.
#include <benchmark/benchmark.h>

#include <ctime>
#include <string>

#include "qcar/config/load.h"
#include "scenario.h"

namespace {

using namespace qcar;

std::vector<road::RoadSample> iso_d_100(const config::Params& p) {
  auto src = road::make_road(road::RoadSpec::parse("iso:D:100:1"), p, 1000.0);
  return bench::sample_road(*src);
}

/// Process CPU time [s]: on a shared machine the wall-clock rate also
/// counts time the benchmark spent waiting for a core.
double cpu_seconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

void report(benchmark::State& state, const plant::Rig& rig, double sim_seconds, double cpu) {
  // Simulated seconds per wall second, and per CPU second of this process.
  state.counters["x_realtime"] =
      benchmark::Counter(sim_seconds, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["x_realtime_cpu"] = sim_seconds * static_cast<double>(state.iterations()) / cpu;
  const auto st = rig.stats();
  state.counters["steps"] = static_cast<double>(st.steps);
  state.counters["rhs"] = static_cast<double>(st.rhs_evals);
  state.counters["jac"] = static_cast<double>(st.jac_evals);
  state.counters["events"] = static_cast<double>(st.root_events);
  state.counters["restarts"] = static_cast<double>(st.restarts);
  state.counters["err_fails"] = static_cast<double>(st.error_test_failures);
  state.counters["newton"] = static_cast<double>(st.nonlinear_iterations);
}

void BM_Passive(benchmark::State& state) {
  const auto p = config::reference_params();
  const auto road = iso_d_100(p);
  plant::Rig rig(p, plant::Mode::Passive);
  const double c0 = cpu_seconds();
  for (auto _ : state) {
    bench::run(rig, road, nullptr);
    benchmark::DoNotOptimize(rig.state().xb);
  }
  report(state, rig, road.back().t - road.front().t, cpu_seconds() - c0);
}

/// The active rig with the general friction model, integrated by `method`
/// (bdf, adams: CVODE; erk: ARKODE's explicit Runge-Kutta) at the default
/// tolerances, or at `rtol` when it is given, under the PA law or open loop
/// (valve at null).
void active_general(benchmark::State& state, const std::string& method, bool pa, double rtol = 0) {
  auto p = config::reference_params();
  p.friction.model = config::FrictionModel::General;
  p.simulation.method = method;
  if (rtol > 0) p.simulation.rtol = rtol;
  const auto road = iso_d_100(p);
  auto law = pa ? controller::make_law("pa", p) : nullptr;
  plant::Rig rig(p, plant::Mode::Active);
  const double c0 = cpu_seconds();
  for (auto _ : state) {
    bench::run(rig, road, law.get());
    benchmark::DoNotOptimize(rig.state().xb);
  }
  report(state, rig, road.back().t - road.front().t, cpu_seconds() - c0);
}
void BM_ActiveGeneralFrictionPA(benchmark::State& state, const char* method) {
  active_general(state, method, true);
}
/// CVODE BDF at rtol = 1e-6: cheaper than at the default, but not within
/// 1e-6 m of a tight run on every road (docs/parameters.md).
void BM_ActiveGeneralFrictionPA_bdf_rtol_1e6(benchmark::State& state) {
  active_general(state, "bdf", true, 1e-6);
}
void BM_ActiveGeneralFrictionOpenLoop(benchmark::State& state, const char* method) {
  active_general(state, method, false);
}
}  // namespace

BENCHMARK(BM_Passive)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_ActiveGeneralFrictionPA, bdf, "bdf")->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_ActiveGeneralFrictionPA, erk, "erk")->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_ActiveGeneralFrictionPA_bdf_rtol_1e6)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_ActiveGeneralFrictionOpenLoop, bdf, "bdf")->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_ActiveGeneralFrictionOpenLoop, erk, "erk")->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_MAIN();
