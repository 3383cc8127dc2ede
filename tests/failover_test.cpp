// Failover and peer death with the real processes: a hot
// standby replaces a SIGKILLed primary in lockstep at the same period, bit for
// bit; a lockstep run with no controller left stops within a second naming the
// dead process and the period; a SIGKILLed plant leaves its signals up to its
// last 100 ms.
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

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

std::optional<int> wait_for(qi::Process& p, std::chrono::milliseconds timeout) {
  auto c = p.wait(timeout);
  if (!c) {
    ADD_FAILURE() << p.name() << " did not exit within " << timeout.count() << " ms";
    p.stop();
  }
  return c;
}

}  // namespace

// Deterministic failover: two controllers run the same law; the primary
// (strength 20) is SIGKILLed mid-run. The plant waits the lockstep grace for
// it, then applies the standby's answer to the same period - the same
// command, so the run still equals `qcar simulate` bit for bit.
TEST(Failover, LockstepHotStandbyReplacesASigkilledPrimaryBitForBit) {
  TempDir dir("qcar_failover_test_");
  const std::string sc = dir / "failover.toml";
  // Killed 1.5 s after the start: both controllers have been discovered by then, even on a loaded machine.
  // Over UDP: a SIGKILLed participant's shared-memory port can cut a live
  // peer's data path in Fast DDS 2.9 (docs/dds.md, "SIGKILL and shared memory").
  std::ofstream(sc) << "[run]\nduration = 40\ntransport = \"udp\"\n[road]\nprofile = \"iso:D:100:3\"\n"
                       "[[controller]]\nlaw = \"pa\"\nstrength = 20\nkill = 1.5\n"
                       "[[controller]]\nlaw = \"pa\"\nstrength = 10\n";
  qi::Process run(bin("qcar"), {"run", sc, "--out", dir / "out", "--profiles", QCAR_PROFILES_FILE}, dir / "run.log");
  const auto code = wait_for(run, 180s);
  ASSERT_EQ(code, 0) << slurp(dir / "run.log");
  const auto d = qcar::recorder::read_measured_csv(dir / "out/signals.csv");
  const auto& ctl = d.col("controller");
  // Who drove: the standby only until the primary's writer was discovered
  // (period 0 waits for every matched controller), then the primary, then -
  // from the period after the kill - the standby to the end. No other hand-over.
  std::size_t k = 0;
  while (k < ctl.size() && ctl[k] == 2.0) ++k;
  const std::size_t primary_from = k;
  while (k < ctl.size() && ctl[k] == 1.0) ++k;
  const std::size_t switch_at = k;
  while (k < ctl.size() && ctl[k] == 2.0) ++k;
  EXPECT_EQ(k, ctl.size()) << "another hand-over at row " << k;
  ASSERT_GT(switch_at, primary_from) << "the primary never drove";
  ASSERT_LT(switch_at, ctl.size()) << "the standby never took over: the run ended before the kill?\n"
                                   << slurp(dir / "run.log");
  for (const double f : d.col("fallback")) ASSERT_EQ(f, 0.0);
  for (const double o : d.col("on_time")) ASSERT_EQ(o, 1.0);
  std::printf("standby took over at period %zu\n", switch_at);

  qcar::sim::ClosedLoopScenario ref_sc;
  ref_sc.params = qcar::config::reference_params();
  ref_sc.road = qcar::road::RoadSpec::parse("iso:D:100:3");
  ref_sc.duration = 40;
  const auto ref = qcar::sim::run_closed_loop(ref_sc);
  ASSERT_EQ(d.rows(), ref.samples.size());
  const auto& xb = d.col("xb");
  const auto& ua = d.col("ua");
  std::size_t differ = 0;
  for (std::size_t k = 0; k < ref.samples.size(); ++k)
    differ += xb[k] != ref.samples[k].sensors.xb || ua[k] != ref.samples[k].ua;
  EXPECT_EQ(differ, 0u);
}

// A dead peer is named: in lockstep with the only controller SIGKILLed, the
// plant stops within a second and says which process died and at which
// period; `qcar run` exits non-zero with that message first and says
// "killed by SIGKILL", not an exit code.
TEST(Failover, LockstepWithNoControllerLeftNamesTheDeadProcess) {
  TempDir dir("qcar_failover_test_");
  const std::string sc = dir / "dead.toml";
  // Killed 2 s after the start (discovery can take a second here), in the middle of a 120 s run.
  std::ofstream(sc) << "[run]\nduration = 120\n[road]\nprofile = \"iso:D:100:3\"\n"
                       "[[controller]]\nlaw = \"pa\"\nkill = 2.0\n";
  const auto t0 = std::chrono::steady_clock::now();
  qi::Process run(bin("qcar"), {"run", sc, "--out", dir / "out", "--profiles", QCAR_PROFILES_FILE}, dir / "run.log");
  const auto code = wait_for(run, 60s);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(code);
  EXPECT_NE(*code, 0);
  const std::string log = slurp(dir / "run.log");
  const auto err = log.find("qcar: error: qcar run: ");
  ASSERT_NE(err, std::string::npos) << log;
  const std::string line = log.substr(err, log.find('\n', err) - err);
  EXPECT_NE(line.find("controller 1 (controller-1) died"), std::string::npos) << line;
  EXPECT_NE(line.find("period"), std::string::npos) << line;
  EXPECT_NE(log.find("controller-1: killed by SIGKILL"), std::string::npos) << log;
  EXPECT_EQ(log.find("exited with code 137"), std::string::npos) << log;
  // Kill at 2 s + the participant lease (0.25 s) + 1 s + the exit: far below the run's 120 s of lockstep.
  EXPECT_LT(wall, 10.0);
  // What ran is kept: the plant ended in order (the error named), its signals up to its last period.
  const auto d = qcar::recorder::read_measured_csv(dir / "out/signals.csv");
  EXPECT_GT(d.rows(), 1000u);
  EXPECT_LT(d.rows(), 120001u);
}

// Nothing recorded is lost when the plant dies: its signals are flushed at
// least every 100 ms, in complete rows, so a SIGKILL 150 ms after period K
// was reported leaves every period up to K in signals.csv.partial.
TEST(Failover, SigkilledPlantLeavesEveryPeriodUpToItsLast100ms) {
  TempDir dir("qcar_failover_test_");
  const int domain = qi::private_domain(151);
  const auto rt = common(domain) + std::vector<std::string>{"--timing", "realtime"};
  auto with = [&](const std::vector<std::string>& a) { return rt + a; };
  qi::load_profiles(QCAR_PROFILES_FILE);
  qi::Participant watcher(domain, qi::Transport::Shm, "signals_test");
  auto status = watcher.reader<msg::Status, msg::StatusPubSubType>(qi::topic::status, "qcar.status.r");
  qi::Process road(bin("qcar-road"), with({}), dir / "road.log");
  qi::Process ctl(bin("qcar-controller"), with({}), dir / "ctl.log");
  qi::Process plant(bin("qcar-plant"), with({"--duration", "20", "--out", dir / "sig.csv"}), dir / "plant.log");
  std::uint64_t seen = 0;
  const auto t0 = std::chrono::steady_clock::now();
  while (seen < 1000 && std::chrono::steady_clock::now() - t0 < 30s) {
    msg::Status s;
    while (status.take(s))
      if (std::string(s.role()) == "plant") seen = std::max<std::uint64_t>(seen, s.seq());
    std::this_thread::sleep_for(5ms);
  }
  ASSERT_GE(seen, 1000u) << slurp(dir / "plant.log");
  std::this_thread::sleep_for(150ms);
  plant.signal(SIGKILL);
  wait_for(plant, 10s);
  EXPECT_FALSE(fs::exists(dir / "sig.csv"));  // not renamed: the run did not end
  const std::string text = slurp(dir / "sig.csv.partial");
  ASSERT_FALSE(text.empty());
  EXPECT_EQ(text.back(), '\n') << "the last row is cut";
  const auto d = qcar::recorder::parse_measured_csv(text, dir / "sig.csv.partial");
  EXPECT_GE(d.rows(), seen + 1) << "periods 0.." << seen << " were reported 150 ms before the kill";
  // Every row complete: as many fields as columns (the reader refuses otherwise), and the time grid intact.
  const auto& t = d.col("t");
  for (std::size_t k = 0; k < t.size(); ++k) ASSERT_NEAR(t[k], k * 1e-3, 1e-9) << k;
}
