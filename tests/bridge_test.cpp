// The hardware bridge end to end: the real qcar-bridge,
// qcar-rig-emulator, qcar-controller and qcar-road binaries, started by
// `qcar run` or by the test, on a private DDS domain; faults injected on the
// rig link by a user-space relay in the test process (qcar::bridge::FaultRelay).
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "qcar/bridge/rig_link.h"
#include "qcar/config/load.h"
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

/// `qcar run SCENARIO --out DIR --json` -> its summary (and the exit code checked).
nlohmann::json qcar_run(const TempDir& dir, const std::string& name, const std::string& scenario_toml,
                        const std::vector<std::string>& extra = {}) {
  const std::string sc = dir / (name + ".toml");
  spit(sc, scenario_toml);
  std::vector<std::string> args = {"run", sc, "--out", dir / name, "--json", "--profiles", QCAR_PROFILES_FILE};
  args.insert(args.end(), extra.begin(), extra.end());
  qi::Process run(bin("qcar"), args, dir / (name + ".log"));
  const int code = wait_ok(run, 150s);
  EXPECT_EQ(code, 0) << slurp(dir / (name + ".log"));
  const std::string text = slurp(dir / (name + ".log"));
  const auto brace = text.find("{\n");
  if (code != 0 || brace == std::string::npos) return {};
  return nlohmann::json::parse(text.substr(brace));
}

}  // namespace

// The same qcar-controller binary and command line (qcar run starts both the
// same way) against qcar-plant and against qcar-bridge + qcar-rig-emulator in
// lockstep: the emulator's rig, driven over the rig link, is the same
// physics, so every signal equals the simulated plant's - and `qcar
// simulate`'s - bit for bit.
TEST(Bridge, LockstepThroughTheEmulatorEqualsThePlantBitForBit) {
  TempDir dir("qcar_bridge_test_");
  const std::string base = "[run]\nduration = 1.6\n[road]\nprofile = \"step\"\n";
  const auto sim = qcar_run(dir, "sim", base);
  const auto bridged = qcar_run(dir, "bridge", base + "[plant]\nbackend = \"bridge\"\n[bridge]\nrig = \"emulator\"\n");
  ASSERT_FALSE(sim.empty());
  ASSERT_FALSE(bridged.empty());
  EXPECT_EQ(bridged["scenario"]["backend"], "bridge");
  EXPECT_EQ(bridged["plant"]["backend"], "bridge");
  EXPECT_GT(bridged["plant"]["link"]["accepted"].get<int>(), 1600);
  // The same summary fields as the simulated run.
  for (const auto& [key, value] : sim["response"].items()) EXPECT_TRUE(bridged["response"].contains(key)) << key;
  for (const auto& [key, value] : sim["plant"].items()) EXPECT_TRUE(bridged["plant"].contains(key)) << key;

  const auto a = qcar::recorder::read_measured_csv(dir / "sim/signals.csv");
  const auto b = qcar::recorder::read_measured_csv(dir / "bridge/signals.csv");
  qcar::sim::ClosedLoopScenario sc;
  sc.params = qcar::config::reference_params();
  sc.road = qcar::road::RoadSpec::parse("step");
  sc.duration = 1.6;
  const auto ref = qcar::sim::run_closed_loop(sc);
  ASSERT_EQ(a.rows(), ref.samples.size());
  ASSERT_EQ(b.rows(), ref.samples.size());
  for (const char* c : {"t", "xr", "xb", "xw", "vb", "vw", "ab", "ua", "fhyd", "p1", "p2", "xs"}) {
    const auto& va = a.col(c);
    const auto& vb = b.col(c);
    std::size_t differ = 0;
    for (std::size_t k = 0; k < va.size(); ++k) differ += va[k] != vb[k];
    EXPECT_EQ(differ, 0u) << "column " << c;
  }
  double peak = 0;
  for (const double x : b.col("xb")) peak = std::max(peak, std::abs(x));
  EXPECT_GT(peak, 1e-3);  // the step moved the body: the comparison means something
  for (std::size_t k = 0; k < ref.samples.size(); ++k) ASSERT_EQ(b.col("xb")[k], ref.samples[k].sensors.xb) << k;
}

// Real time through the emulator: the rig's clock paces the loop; the
// summary has the plant's fields and the link's round trip and jitter.
TEST(Bridge, RealTimeThroughTheEmulatorReportsTheLinkRoundTrip) {
  TempDir dir("qcar_bridge_test_");
  const auto j = qcar_run(dir, "rt",
                          "[run]\ntiming = \"realtime\"\nduration = 1.5\n[plant]\nbackend = \"bridge\"\n"
                          "[bridge]\nrig = \"emulator\"\n");
  ASSERT_FALSE(j.empty());
  const auto& p = j["plant"];
  EXPECT_EQ(p["periods"].get<int>(), 1501);
  // No fallback once the controller answers (before its first answer - discovery - the valve is at null).
  const auto d = qcar::recorder::read_measured_csv(dir / "rt/signals.csv");
  const auto& on_time = d.col("on_time");
  const auto& fallback = d.col("fallback");
  std::size_t first = 0;
  while (first < on_time.size() && on_time[first] == 0.0) ++first;
  ASSERT_LT(first, on_time.size()) << "no period was answered in time";
  std::size_t fallbacks_after = 0;
  for (std::size_t k = first; k < fallback.size(); ++k) fallbacks_after += fallback[k] != 0.0;
  EXPECT_EQ(fallbacks_after, 0u);
  // Most periods answered in time on a loaded 2-core machine (the figures are the benchmark's business).
  EXPECT_LT(p["missing_commands"].get<int>(), 300);
  const auto& l = p["link"];
  EXPECT_GT(l["accepted"].get<int>(), 1400);
  EXPECT_EQ(l["crc_failed"].get<int>(), 0);
  EXPECT_GT(l["rtt_p50_us"].get<double>(), 0.0);
  EXPECT_GE(l["rtt_p99_us"].get<double>(), l["rtt_p50_us"].get<double>());
  EXPECT_GT(l["jitter_p99_us"].get<double>(), 0.0);
}

// Faults on the link, injected by a relay between bridge and emulator: lost,
// duplicated, reordered and corrupted frames are refused and counted at both
// ends; a blackout trips the emulator's watchdog (the valve at null), the
// bridge's status says FALLBACK, and both recover when frames flow again.
TEST(Bridge, LinkFaultsAreCountedAndTheWatchdogTripsAndRecovers) {
  TempDir dir("qcar_bridge_test_");
  const int domain = qi::private_domain(41);
  qi::Process emu(bin("qcar-rig-emulator"),
                  {"--bind", "127.0.0.1:0", "--port-file", dir / "emu.port", "--watchdog", "20", "--summary",
                   dir / "emu.json"},
                  dir / "emu.log");
  std::string port;
  for (int i = 0; i < 500 && port.empty(); ++i) {
    std::ifstream(dir / "emu.port") >> port;
    if (port.empty()) std::this_thread::sleep_for(10ms);
  }
  ASSERT_FALSE(port.empty()) << slurp(dir / "emu.log");
  qcar::bridge::RelayFaults clean;
  qcar::bridge::FaultRelay relay(0, "127.0.0.1:" + port, clean, clean);
  const auto rt = common(domain) + std::vector<std::string>{"--timing", "realtime"};
  auto with = [&](const std::vector<std::string>& a) { return rt + a; };
  qi::load_profiles(QCAR_PROFILES_FILE);
  qi::Participant watcher(domain, qi::Transport::Shm, "bridge_test");
  auto status = watcher.reader<msg::Status, msg::StatusPubSubType>(qi::topic::status, "qcar.status.r");
  qi::Process road(bin("qcar-road"), with({}), dir / "road.log");
  qi::Process ctl(bin("qcar-controller"), with({}), dir / "ctl.log");
  qi::Process bridge(bin("qcar-bridge"),
                     with({"--rig-link", "127.0.0.1:" + std::to_string(relay.port()), "--duration", "5", "--summary",
                           dir / "bridge.json"}),
                     dir / "bridge.log");
  // Wait for the loop to run, then: faults for 1 s, a blackout of 0.3 s, clean again.
  bool running = false;
  const auto t0 = std::chrono::steady_clock::now();
  while (!running && std::chrono::steady_clock::now() - t0 < 30s) {
    msg::Status s;
    while (status.take(s))
      if (std::string(s.role()) == "plant" && s.state() == msg::ProcessState::RUNNING && s.seq() > 100) running = true;
    std::this_thread::sleep_for(20ms);
  }
  ASSERT_TRUE(running) << slurp(dir / "bridge.log");
  qcar::bridge::RelayFaults bad;
  bad.loss = 0.05;
  bad.duplicate = 0.05;
  bad.reorder = 0.05;
  bad.corrupt = 0.03;
  bad.seed = 7;
  relay.set_faults(bad, bad);
  std::this_thread::sleep_for(1000ms);
  relay.set_faults(clean, clean);
  relay.set_blackout(true);
  bool saw_fallback = false;
  const auto b0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - b0 < 300ms) {
    std::this_thread::sleep_for(10ms);
  }
  relay.set_blackout(false);
  bool saw_recovery = false;
  const auto r0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - r0 < 1500ms) {
    msg::Status s;
    while (status.take(s)) {
      if (std::string(s.role()) != "plant") continue;
      if (s.state() == msg::ProcessState::FALLBACK && s.fallback()) saw_fallback = true;
      if (saw_fallback && s.state() == msg::ProcessState::RUNNING && !s.fallback()) saw_recovery = true;
    }
    std::this_thread::sleep_for(10ms);
  }
  ASSERT_EQ(wait_ok(bridge, 60s), 0) << slurp(dir / "bridge.log");
  emu.signal(SIGTERM);
  // Stopped by a signal: 130, as every executable.
  EXPECT_EQ(wait_ok(emu, 10s), 130) << slurp(dir / "emu.log");
  EXPECT_TRUE(saw_fallback) << "the bridge's status never said the rig's valve was at null\n" << slurp(dir / "bridge.log");
  EXPECT_TRUE(saw_recovery) << slurp(dir / "bridge.log");

  const auto c = relay.counts();
  EXPECT_GT(c.dropped, 0u);
  EXPECT_GT(c.duplicated, 0u);
  EXPECT_GT(c.reordered, 0u);
  EXPECT_GT(c.corrupted, 0u);
  const auto e = nlohmann::json::parse(slurp(dir / "emu.json"));
  const auto b = nlohmann::json::parse(slurp(dir / "bridge.json"));
  const auto& l = b["link"];
  // Both ends refused what the relay spoiled: corrupted frames by their CRC,
  // copies as duplicates, held-back frames as out of order (or stale).
  EXPECT_GT(e["crc_failed"].get<int>() + e["malformed"].get<int>(), 0) << e.dump();
  EXPECT_GT(l["crc_failed"].get<int>() + l["malformed"].get<int>(), 0) << l.dump();
  EXPECT_GT(e["duplicate"].get<int>() + e["stale"].get<int>(), 0) << e.dump();
  EXPECT_GT(l["duplicate"].get<int>(), 0) << l.dump();
  EXPECT_GT(l["out_of_order"].get<int>(), 0) << l.dump();
  EXPECT_GE(e["watchdog_trips"].get<int>(), 1) << e.dump();
  EXPECT_GE(e["watchdog_recoveries"].get<int>(), 1) << e.dump();
  EXPECT_GE(l["watchdog_trips"].get<int>(), 1) << l.dump();
  // The rig's clock is the master: periods the blackout swallowed are gone, the run still ends.
  EXPECT_FALSE(b["interrupted"].get<bool>());
  EXPECT_GT(b["periods"].get<int>(), 4000);
  EXPECT_LE(b["periods"].get<int>(), 5001);
}

// The user story end to end: a rig (the emulator) with body-bearing friction
// the nominal model lacks (eq. 9, general form) and sensor noise, run through
// the bridge with the same controller, recorded; `qcar diagnose run.mcap`
// names body friction as the cause and gives the extended model's gain.
TEST(Bridge, DiagnosingARecordingThroughTheBridgeNamesTheEmulatorsHiddenFriction) {
  TempDir dir("qcar_bridge_test_");
  spit(dir / "emulator.toml", "[friction]\nmodel = \"general\"\n");
  const auto j = qcar_run(dir, "fric",
                          "[run]\nduration = 6\n[road]\nprofile = \"iso:D:50:4\"\n[plant]\nbackend = \"bridge\"\n"
                          "[bridge]\nrig = \"emulator\"\nparams = \"emulator.toml\"\nnoise = 2e-5\nnoise_seed = 3\n",
                          {"--record", dir / "run.mcap"});
  ASSERT_FALSE(j.empty());
  qi::Process diag(bin("qcar"), {"diagnose", dir / "run.mcap", "--json", dir / "diag.json", "--quiet"},
                   dir / "diagnose.log");
  ASSERT_EQ(wait_ok(diag, 240s), 0) << slurp(dir / "diagnose.log");
  const auto r = nlohmann::json::parse(slurp(dir / "diag.json"));
  // The cause named, with the extended model's gain; the remaining residual's
  // verdict (explained or not) depends on channels the emulator adds no noise
  // to (accelerations, pressures), so it is printed, not asserted.
  ASSERT_FALSE(r["causes"].empty()) << r["summary"];
  EXPECT_EQ(r["causes"][0]["name"], "body_friction") << r["causes"].dump(2).substr(0, 4000);
  EXPECT_GT(r["causes"][0]["gain_pct"].get<double>(), 30.0) << r["causes"][0].dump(2);
  EXPECT_GT(r["gain"]["improvement_pct"]["xb"].get<double>(), 80.0) << r["gain"].dump(2);
  std::printf("diagnosis of the bridged recording: %s; first cause %s, held-out gain %.1f %%\n",
              r["verdict"].get<std::string>().c_str(), r["causes"][0]["name"].get<std::string>().c_str(),
              r["causes"][0]["gain_pct"].get<double>());
}
