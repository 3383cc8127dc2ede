// Control-law plugins across processes: the example plugin drives
// `qcar run` in lockstep bit for bit equal to the in-process run and to
// `qcar simulate --controller plugin:...`; a live swap PA -> stronger plugin
// -> (plugin SIGKILLed) PA, with every period's command recomputed from the
// period's measurement by the law the `controller` column names.
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "qcar/config/load.h"
#include "qcar/controller/law.h"
#include "qcar/idl/dds.h"
#include "qcar/idl/launch.h"
#include "qcar/recorder/measured_csv.h"
#include "qcar/sim/closed_loop.h"

namespace qi = qcar::idl;
namespace msg = qcar::msg;
namespace fs = std::filesystem;
using namespace std::chrono_literals;

#include "qcar/test/support.h"

using namespace qcar::test;

namespace {

const std::string kHook = std::string(QCAR_LAW_DIR) + "/qcar_law_hook.so";
/// Every column both have, sample by sample, as exact doubles.
void expect_same_signals(const qcar::sim::ClosedLoopResult& ref, const qcar::recorder::MeasuredData& d,
                         const std::string& what) {
  ASSERT_EQ(d.rows(), ref.samples.size()) << what;
  using S = qcar::sim::LoopSample;
  const std::vector<std::pair<const char*, double (*)(const S&)>> cols = {
      {"t", [](const S& s) { return s.sensors.t; }},       {"xr", [](const S& s) { return s.sensors.xr; }},
      {"xb", [](const S& s) { return s.sensors.xb; }},     {"xw", [](const S& s) { return s.sensors.xw; }},
      {"ab", [](const S& s) { return s.sensors.ab; }},     {"ua", [](const S& s) { return s.ua; }},
      {"fhyd", [](const S& s) { return s.sensors.fhyd; }}, {"p1", [](const S& s) { return s.sensors.p1; }},
      {"p2", [](const S& s) { return s.sensors.p2; }},     {"xs", [](const S& s) { return s.sensors.xs; }},
      {"vb", [](const S& s) { return s.sensors.vb; }},     {"vw", [](const S& s) { return s.sensors.vw; }}};
  int compared = 0;
  for (const auto& [name, get] : cols) {
    if (!d.has(name)) continue;
    ++compared;
    const auto& v = d.col(name);
    std::size_t differ = 0, first = 0;
    for (std::size_t k = 0; k < v.size(); ++k)
      if (v[k] != get(ref.samples[k]) && differ++ == 0) first = k;
    EXPECT_EQ(differ, 0u) << what << ": column " << name << " differs at " << differ << " samples, first at k = "
                          << first;
  }
  EXPECT_GE(compared, 10) << what;
}

}  // namespace

// The example plugin, loaded by qcar-controller under
// `qcar run` in lockstep, gives the very signals of the in-process run and
// of `qcar simulate --controller plugin:...`.
TEST(PluginLockstep, QcarRunWithThePluginEqualsQcarSimulateBitForBit) {
  TempDir dir("qcar_plugin_test_");
  std::ofstream(dir / "hook.toml") << "c_sky = 3000.0\nc_gnd = 400.0\n";
  std::ofstream(dir / "run.toml") << "[run]\nmode = \"active\"\ntiming = \"lockstep\"\nduration = 1.6\n"
                                  << "[road]\nprofile = \"step\"\n"
                                  << "[[controller]]\nlaw = \"plugin:" << kHook << "\"\nlaw_config = \"hook.toml\"\n";
  qi::Process run(bin("qcar"), {"run", dir / "run.toml", "--out", dir / "out", "--domain",
                                std::to_string(qi::private_domain(7))},
                  dir / "run.log");
  ASSERT_EQ(wait_ok(run, 90s), 0) << slurp(dir / "run.log");
  qi::Process sim(bin("qcar"), {"simulate", "--controller", "plugin:" + kHook, "--law-config", dir / "hook.toml",
                                "--duration", "1.6", "--out", dir / "sim.csv"},
                  dir / "sim.log");
  ASSERT_EQ(wait_ok(sim, 60s), 0) << slurp(dir / "sim.log");

  qcar::sim::ClosedLoopScenario sc;
  sc.params = qcar::config::reference_params();
  sc.road = qcar::road::RoadSpec::parse("step");
  sc.controller = qcar::controller::law_spec("plugin:" + kHook, dir / "hook.toml");
  sc.duration = 1.6;
  const auto ref = qcar::sim::run_closed_loop(sc);
  EXPECT_EQ(ref.controller, "plugin:hook");
  expect_same_signals(ref, qcar::recorder::read_measured_csv(dir / "out/signals.csv"), "qcar run (DDS lockstep)");
  const auto simd = qcar::recorder::read_measured_csv(dir / "sim.csv");
  expect_same_signals(ref, simd, "qcar simulate");
  EXPECT_EQ(simd.metadata.at("controller"), "plugin:hook");
  // Not PA's run in disguise: the plugin's commands differ from PA's.
  sc.controller = "pa";
  const auto pa = qcar::sim::run_closed_loop(sc);
  std::size_t differ = 0;
  for (std::size_t k = 0; k < pa.samples.size(); ++k) differ += pa.samples[k].ua != ref.samples[k].ua;
  EXPECT_GT(differ, 500u);  // of the 600 periods after the step at 1 s (the rig is at rest before)
}

// A plugin that does not load is bad input for every process that takes a law.
TEST(PluginLockstep, ABrokenPluginIsRefusedByEveryEntryPointNamingTheFile) {
  TempDir dir("qcar_plugin_test_");
  const std::string missing = dir / "no_such_law.so";
  for (const auto& args : std::vector<std::vector<std::string>>{
           {"simulate", "--controller", "plugin:" + missing, "--duration", "0.1"},
           {"compare-laws", "--law", "pa", "plugin:" + missing, "--duration", "0.1"}}) {
    qi::Process p(bin("qcar"), args, dir / "q.log");
    EXPECT_EQ(wait_ok(p, 30s), 2) << slurp(dir / "q.log");
    EXPECT_NE(slurp(dir / "q.log").find(missing), std::string::npos) << slurp(dir / "q.log");
  }
  qi::Process c(bin("qcar-controller"), common(qi::private_domain(9)) + std::vector<std::string>{"--law", "plugin:" + missing},
                dir / "c.log");
  EXPECT_EQ(wait_ok(c, 30s), 2) << slurp(dir / "c.log");
  EXPECT_NE(slurp(dir / "c.log").find(missing), std::string::npos) << slurp(dir / "c.log");
}

// live swaps between implementations, in lockstep (the plant
// waits for its owner's command: no period is lost, so the hand-overs are
// exact). PA (strength 10, id 1) from the start; the example plugin
// (strength 20, id 2) once the plant is past period 200: it takes over; it is
// SIGKILLed once it has driven 300 periods: PA takes back over after the
// plugin's liveliness lease; the plant is stopped (SIGINT) once PA has driven
// 300 periods again. Every step waits for the plant's status, not for the
// wall clock: the run is long (600 s simulated) and ends when the test has seen
// what it needs, so the plugin's start-up (about 0.5 s quiet, seconds on a
// loaded machine) always falls inside it.
TEST(PluginSwap, PaThenAStrongerPluginThenPaAgainEachPeriodDrivenByTheNamedLaw) {
  TempDir dir("qcar_plugin_test_");
  const int domain = qi::private_domain(17);
  std::ofstream(dir / "hook.toml") << "c_sky = 3000.0\nc_gnd = 0.0\n";
  qi::load_profiles(QCAR_PROFILES_FILE);
  // Over UDP, as every test that SIGKILLs a lockstep controller ("SIGKILL and
  // shared memory", docs/dds.md): over shared memory the plugin's SIGKILL
  // also cut PA's command path once in a soak run (PA's command participant
  // dropped, the plant stopped: "none is left to answer").
  const auto udp = std::vector<std::string>{"--transport", "udp"};
  qi::Participant watcher(domain, qi::Transport::Udp, "swap_test");
  auto status = watcher.reader<msg::Status, msg::StatusPubSubType>(qi::topic::status, "qcar.status.r");
  qi::Process road(bin("qcar-road"), common(domain) + udp + std::vector<std::string>{"--road", "step"}, dir / "road.log");
  qi::Process a(bin("qcar-controller"), common(domain) + udp + std::vector<std::string>{"--law", "pa", "--strength", "10",
                                                                                  "--id", "1"},
                dir / "a.log");
  qi::Process plant(bin("qcar-plant"), common(domain) + udp + std::vector<std::string>{"--duration", "600", "--out",
                                                                                 dir / "sig.csv", "--summary",
                                                                                 dir / "sum.json"},
                    dir / "plant.log");
  qi::Process b;
  bool b_started = false;
  enum { Pa, Plugin, Killed } phase = Pa;
  std::uint64_t takeover_seq = 0, pa_again_seq = 0;
  bool status_said_plugin = false, status_said_pa_again = false, stopped = false;
  const auto end = std::chrono::steady_clock::now() + 90s;
  msg::Status s;
  while (plant.running() && std::chrono::steady_clock::now() < end) {
    status.wait(50ms);
    while (status.take(s)) {
      if (std::string(s.role()) != "plant") continue;
      if (phase == Pa && s.seq() >= 200 && !b_started) {
        b_started = true;
        b = qi::Process(bin("qcar-controller"),
                        common(domain) + udp + std::vector<std::string>{"--law", "plugin:" + kHook, "--law-config",
                                                                  dir / "hook.toml", "--strength", "20", "--id", "2"},
                        dir / "b.log");
      }
      if (phase == Pa && s.active_controller() == 2) {
        phase = Plugin;
        takeover_seq = s.seq();
        status_said_plugin = true;
      }
      if (phase == Plugin && s.active_controller() == 2 && s.seq() >= takeover_seq + 300) {
        b.signal(SIGKILL);
        phase = Killed;
      }
      if (phase == Killed && s.active_controller() == 1 && !status_said_pa_again) {
        status_said_pa_again = true;
        pa_again_seq = s.seq();
      }
      if (status_said_pa_again && !stopped && s.seq() >= pa_again_seq + 300) {
        plant.signal(SIGINT);  // the run has shown every hand-over: end it (the signals file is completed)
        stopped = true;
      }
    }
  }
  ASSERT_TRUE(stopped) << "the plant ran out of its 600 s or the test's 90 s before PA drove again (phase " << phase
                       << ")\n" << slurp(dir / "plant.log") << "\n--- plugin:\n" << slurp(dir / "b.log");
  ASSERT_EQ(wait_ok(plant, 10s), 130) << slurp(dir / "plant.log");
  // The plant's status said FAILED (stopped early): the others end with it.
  EXPECT_EQ(wait_ok(a, 10s), 0) << slurp(dir / "a.log");
  EXPECT_EQ(wait_ok(road, 10s), 0) << slurp(dir / "road.log");
  EXPECT_TRUE(status_said_plugin && status_said_pa_again) << "the plant's status did not name each law in turn";

  const auto d = qcar::recorder::read_measured_csv(dir / "sig.csv");
  const auto& ctl = d.col("controller");
  const auto& cmd_seq = d.col("cmd_seq");
  const auto& fb = d.col("fallback");
  ASSERT_GT(d.rows(), pa_again_seq);
  // Runs of the controller column: exactly PA, plugin, PA.
  std::vector<std::pair<double, std::size_t>> runs;
  for (std::size_t k = 0; k < ctl.size(); ++k)
    if (runs.empty() || runs.back().first != ctl[k]) runs.push_back({ctl[k], k});
  ASSERT_EQ(runs.size(), 3u) << "controller column runs: " << runs.size();
  EXPECT_EQ(runs[0].first, 1.0);
  EXPECT_EQ(runs[1].first, 2.0);
  EXPECT_EQ(runs[2].first, 1.0);
  EXPECT_GE(runs[2].second - runs[1].second, 300u);
  std::printf("hand-overs: PA -> plugin at period %zu, plugin -> PA at period %zu\n", runs[1].second, runs[2].second);
  // Each period: the command answers its own measurement, no fallback, and is
  // exactly what the law the column names computes from that measurement.
  const auto p = qcar::config::reference_params();
  auto pa = qcar::controller::make_law("pa", p);
  auto hook = qcar::controller::make_law("plugin:" + kHook, p, dir / "hook.toml");
  std::size_t wrong = 0, first_wrong = 0, hook_nonzero = 0;
  for (std::size_t k = 0; k < d.rows(); ++k) {
    ASSERT_EQ(cmd_seq[k], static_cast<double>(k)) << "row " << k;
    ASSERT_EQ(fb[k], 0.0) << "fallback at row " << k;
    qcar::controller::Measurement m;
    m.seq = k;
    m.t = d.col("t")[k];
    m.vb = d.col("vb")[k];
    m.vw = d.col("vw")[k];
    m.fhyd = d.col("fhyd")[k];
    m.xb = d.col("xb")[k];
    m.xw = d.col("xw")[k];
    m.xr = d.col("xr")[k];
    const double ua_pa = pa->update(m).ua, ua_hook = hook->update(m).ua;
    const double want = ctl[k] == 2.0 ? ua_hook : ua_pa;
    if (d.col("ua")[k] != want && wrong++ == 0) first_wrong = k;
    if (ctl[k] == 2.0 && ua_hook != ua_pa) ++hook_nonzero;
  }
  EXPECT_EQ(wrong, 0u) << "first at row " << first_wrong;
  EXPECT_GT(hook_nonzero, 200u) << "the plugin's commands must differ from PA's for the check to mean something";
  const auto sum = nlohmann::json::parse(slurp(dir / "sum.json"));
  EXPECT_GE(sum["controller_switches"].get<int>(), 2) << sum.dump();
}
