// Cross-process integration tests: the real qcar-plant, qcar-road and
// qcar-controller binaries on a private DDS domain per test, each bounded in
// time (CTest TIMEOUT and per-wait timeouts), no child left behind (every
// Process kills its child in its destructor). Assertions are on what the
// processes published or wrote, never on their printed text alone.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <cstring>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "qcar/config/load.h"
#include "qcar/idl/dds.h"
#include "qcar/idl/launch.h"
#include "qcar/recorder/mcap.h"
#include "qcar/recorder/measured_csv.h"
#include "qcar/sim/closed_loop.h"

namespace qi = qcar::idl;
namespace msg = qcar::msg;
namespace fs = std::filesystem;
using namespace std::chrono_literals;

#include "qcar/test/support.h"
#include "qcar/test/bitwise.h"

using namespace qcar::test;

namespace {

/// Index of the first row at/after `from` whose controller column equals id; -1 if none.
long first_row_with(const std::vector<double>& ctl, double id, std::size_t from = 0) {
  for (std::size_t i = from; i < ctl.size(); ++i)
    if (ctl[i] == id) return static_cast<long>(i);
  return -1;
}

}  // namespace

// A lockstep run over DDS equals the in-process run bit for
// bit, on every sample of every signal. Active rig, PA law, step road, over
// the step at 1 s; and the passive rig on an ISO road.
TEST(Lockstep, EqualsInProcessClosedLoopBitForBit) {
  TempDir dir("qcar_dds_test_");
  const int domain = qi::private_domain(3);
  struct Case {
    const char* mode;
    const char* law;
    const char* road;
    double duration;
  };
  for (const Case c : {Case{"active", "pa", "step", 1.6}, Case{"passive", "passive", "iso:C:50:3", 0.5}}) {
    SCOPED_TRACE(std::string(c.mode) + " " + c.road);
    qi::Process road(bin("qcar-road"), common(domain) + std::vector<std::string>{"--road", c.road},
                     dir / "road.log");
    qi::Process ctl(bin("qcar-controller"), common(domain) + std::vector<std::string>{"--law", c.law},
                    dir / "controller.log");
    qi::Process plant(bin("qcar-plant"),
                      common(domain) + std::vector<std::string>{"--mode", c.mode, "--duration",
                                                                std::to_string(c.duration), "--out", dir / "sig.csv",
                                                                "--summary", dir / "sum.json"},
                      dir / "plant.log");
    ASSERT_EQ(wait_ok(plant, 90s), 0) << slurp(dir / "plant.log");
    EXPECT_EQ(wait_ok(ctl, 10s), 0) << slurp(dir / "controller.log");
    EXPECT_EQ(wait_ok(road, 10s), 0) << slurp(dir / "road.log");

    qcar::sim::ClosedLoopScenario sc;
    sc.params = qcar::config::reference_params();
    sc.mode = qcar::plant::mode_from_string(c.mode);
    sc.road = qcar::road::RoadSpec::parse(c.road);
    sc.controller = c.law;
    sc.duration = c.duration;
    const auto ref = qcar::sim::run_closed_loop(sc);
    const auto d = qcar::recorder::read_measured_csv(dir / "sig.csv");
    compare_bitwise(ref, d);
    // the response is not trivially zero (the comparison means something)
    double peak = 0;
    for (const auto& s : ref.samples) peak = std::max(peak, std::abs(s.sensors.xb));
    EXPECT_GT(peak, 1e-4);
  }
}

// The road's flow control: with a window (10) shorter than the plant's
// progress period (200), the road runs dry between two progress samples;
// the plant then says where it is when it waits, and the lockstep run still
// completes and still equals the in-process run bit for bit.
TEST(Lockstep, RoadWindowShorterThanTheProgressPeriodStillCompletes) {
  TempDir dir("qcar_dds_test_");
  const int domain = qi::private_domain(5);
  qi::Process road(bin("qcar-road"), common(domain) + std::vector<std::string>{"--road", "step", "--window", "10"},
                   dir / "road.log");
  qi::Process ctl(bin("qcar-controller"), common(domain) + std::vector<std::string>{"--law", "pa"},
                  dir / "controller.log");
  qi::Process plant(bin("qcar-plant"),
                    common(domain) + std::vector<std::string>{"--duration", "1.2", "--progress-every", "200", "--out",
                                                              dir / "sig.csv", "--summary", dir / "sum.json"},
                    dir / "plant.log");
  ASSERT_EQ(wait_ok(plant, 90s), 0) << slurp(dir / "plant.log");
  // Not a speed check: without the plant's word when it waits, the road would
  // move only by its 500 ms status fallback, 10 samples at a time (>= 60 s).
  EXPECT_LT(nlohmann::json::parse(slurp(dir / "sum.json")).at("wall_s").get<double>(), 30.0);
  EXPECT_EQ(wait_ok(ctl, 10s), 0) << slurp(dir / "controller.log");
  EXPECT_EQ(wait_ok(road, 10s), 0) << slurp(dir / "road.log");
  qcar::sim::ClosedLoopScenario sc;
  sc.params = qcar::config::reference_params();
  sc.road = qcar::road::RoadSpec::parse("step");
  sc.controller = "pa";
  sc.duration = 1.2;
  compare_bitwise(qcar::sim::run_closed_loop(sc), qcar::recorder::read_measured_csv(dir / "sig.csv"));
}

// A plant that writes no qcar/progress (a hardware bridge, say): the road
// follows the period in the plant's status instead. The test plays that
// plant: it takes the road samples and says, in its status only, that it is
// 5 periods behind the newest one; the road must go far beyond its first
// window (60) and end when the status says FINISHED.
TEST(Road, FollowsThePlantStatusWhenNoProgressComes) {
  TempDir dir("qcar_dds_test_");
  const int domain = qi::private_domain(11);
  qi::load_profiles(QCAR_PROFILES_FILE);
  qi::Participant bridge(domain, qi::Transport::Shm, "bridge_test");
  auto road_r = bridge.reader<msg::RoadSample, msg::RoadSamplePubSubType>(
      qi::topic::road, qi::endpoint_profile("lockstep", "road", false, qi::Transport::Shm));
  auto status_w = bridge.writer<msg::Status, msg::StatusPubSubType>(qi::topic::status, "qcar.status.w");
  qi::Process road(bin("qcar-road"), common(domain) + std::vector<std::string>{"--road", "step"}, dir / "road.log");
  std::uint64_t newest = 0, expected = 0;
  bool in_order = true;
  msg::RoadSample r;
  msg::Status st;
  st.name("plant");
  st.role("plant");
  st.state(msg::ProcessState::RUNNING);
  const auto end = std::chrono::steady_clock::now() + 30s;
  auto last_status = std::chrono::steady_clock::now();
  while (newest < 300 && std::chrono::steady_clock::now() < end) {
    road_r.wait(20ms);
    while (road_r.take(r)) {
      if (r.seq() == expected) ++expected;
      else if (r.seq() > expected) in_order = false;  // repeats (seq < expected) are allowed
      newest = std::max(newest, r.seq());
    }
    if (std::chrono::steady_clock::now() - last_status > 100ms) {
      st.seq(newest > 5 ? newest - 5 : 0);
      status_w.write(st);
      last_status = std::chrono::steady_clock::now();
    }
  }
  EXPECT_GE(newest, 300u) << "the road did not follow the plant's status beyond sample " << newest;
  EXPECT_TRUE(in_order) << "a road sample was skipped (expected " << expected << ")";
  st.state(msg::ProcessState::FINISHED);
  status_w.write(st);
  EXPECT_EQ(wait_ok(road, 10s), 0) << slurp(dir / "road.log");
}

// Every process ends with the run, however it was started: the plant is
// SIGKILLed mid-run (no last status, no goodbye announcement), and the road
// and the controller, started by hand without --stay, exit on their own once
// the plant's participant is gone (its 250 ms lease, then their --dead-after,
// 0.5 s), with their summary;
// with --stay a controller keeps running.
TEST(RunEnd, RoadAndControllerExitWithin2sOfASigkilledPlant) {
  TempDir dir("qcar_dds_test_");
  const int domain = qi::private_domain(12);
  qi::load_profiles(QCAR_PROFILES_FILE);
  // Over UDP, as every SIGKILL test ("SIGKILL and shared memory", docs/dds.md):
  // over shared memory a survivor's last writes to the dead plant's port
  // waited: in 2 of 8 runs the exits took 1.7 and 2.2 s instead of 0.9 s.
  const auto udp = std::vector<std::string>{"--transport", "udp"};
  qi::Participant watcher(domain, qi::Transport::Udp, "end_test");
  auto status = watcher.reader<msg::Status, msg::StatusPubSubType>(qi::topic::status, "qcar.status.r");
  qi::Process road(bin("qcar-road"), common(domain) + udp, dir / "road.log");
  qi::Process ctl(bin("qcar-controller"), common(domain) + udp + std::vector<std::string>{"--id", "1"}, dir / "ctl.log");
  qi::Process stay(bin("qcar-controller"),
                   common(domain) + udp + std::vector<std::string>{"--id", "2", "--strength", "5", "--stay"},
                   dir / "stay.log");
  qi::Process plant(bin("qcar-plant"), common(domain) + udp + std::vector<std::string>{"--duration", "600"},
                    dir / "plant.log");
  // The plant has run: its status is past period 500.
  msg::Status s;
  const bool ran = eventually(
      [&] {
        status.wait(20ms);
        while (status.take(s))
          if (std::string(s.role()) == "plant" && s.seq() > 500) return true;
        return false;
      },
      60s);
  ASSERT_TRUE(ran) << slurp(dir / "plant.log");
  plant.signal(SIGKILL);
  const auto killed = std::chrono::steady_clock::now();
  ASSERT_TRUE(plant.wait(5s).has_value());
  const auto road_code = road.wait(10s);
  const double road_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count();
  const auto ctl_code = ctl.wait(10s);
  const double ctl_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count();
  std::printf("after the plant's SIGKILL: the road exited after %.2f s, the controller after %.2f s\n", road_s, ctl_s);
  ASSERT_EQ(road_code, std::optional<int>(0)) << slurp(dir / "road.log");
  ASSERT_EQ(ctl_code, std::optional<int>(0)) << slurp(dir / "ctl.log");
  EXPECT_LE(road_s, 2.0) << slurp(dir / "road.log");
  EXPECT_LE(ctl_s, 2.0) << slurp(dir / "ctl.log");
  EXPECT_NE(slurp(dir / "road.log").find("participant of plant 'plant' is gone"), std::string::npos)
      << slurp(dir / "road.log");
  EXPECT_NE(slurp(dir / "ctl.log").find("answered"), std::string::npos) << "no summary: " << slurp(dir / "ctl.log");
  // --stay: still running well after the others left.
  EXPECT_FALSE(stay.wait(1s).has_value()) << slurp(dir / "stay.log");
  stay.signal(SIGINT);
  EXPECT_EQ(wait_ok(stay, 10s), 130) << slurp(dir / "stay.log");
}

// Swap and failover with real processes in real time.
// Controller A (strength 10) runs from the start; B (strength 20) starts
// mid-run and takes over with at most one period without a fresh command;
// B is SIGKILLed and A takes over within the liveliness lease (250 ms) plus
// one announcement period and scheduling slack. At 250 Hz: the test shares
// two cores with the rest of the suite, and a 4 ms period leaves the
// scheduler room; the ownership logic does not depend on the rate.
TEST(Ownership, StrongerControllerTakesOverAndWeakerTakesBackAfterSigkill) {
  TempDir dir("qcar_dds_test_");
  const int domain = qi::private_domain(61);
  const double rate = 250;
  const auto rt = std::vector<std::string>{"--timing", "realtime", "--rate", "250"};
  qi::Process road(bin("qcar-road"), common(domain) + rt, dir / "road.log");
  qi::Process a(bin("qcar-controller"), common(domain) + rt + std::vector<std::string>{"--strength", "10", "--id", "1"},
                dir / "a.log");
  qi::Process plant(bin("qcar-plant"),
                    common(domain) + std::vector<std::string>{"--timing", "realtime", "--rate", "250", "--duration", "6", "--out",
                                                              dir / "sig.csv", "--summary", dir / "sum.json",
                                                              "--fallback-after", "0.5"},
                    dir / "plant.log");
  std::this_thread::sleep_for(2000ms);
  qi::Process b(bin("qcar-controller"), common(domain) + rt + std::vector<std::string>{"--strength", "20", "--id", "2"},
                dir / "b.log");
  std::this_thread::sleep_for(2000ms);
  b.signal(SIGKILL);
  ASSERT_EQ(wait_ok(plant, 30s), 0) << slurp(dir / "plant.log");
  wait_ok(a, 10s);
  wait_ok(road, 10s);

  const auto d = qcar::recorder::read_measured_csv(dir / "sig.csv");
  const auto& ctl = d.col("controller");
  const auto& seq = d.col("cmd_seq");
  const long a0 = first_row_with(ctl, 1);
  ASSERT_GE(a0, 0) << "controller A never drove the plant";
  const long b0 = first_row_with(ctl, 2, a0);
  ASSERT_GT(b0, a0) << "controller B never took over";
  // Takeover: the last command from A and the first from B are at most two seqs apart
  // (no gap of more than one control period).
  EXPECT_LE(seq[b0] - seq[b0 - 1], 2.0) << "takeover gap at row " << b0;
  // B's death: the last row B drove. The plant follows the strongest
  // controller whose answer to THIS period came in time,
  // so A answers the very next periods - no lease to wait for, no fallback.
  long b_last = static_cast<long>(ctl.size()) - 1;
  while (b_last > b0 && ctl[b_last] != 2.0) --b_last;
  const long a1 = first_row_with(ctl, 1, b_last);
  ASSERT_GT(a1, b_last) << "controller A never took back over after B was killed";
  const auto& on_time = d.col("on_time");
  const auto& fallback = d.col("fallback");
  long a1_on_time = a1;
  while (a1_on_time < static_cast<long>(ctl.size()) && !(ctl[a1_on_time] == 1.0 && on_time[a1_on_time] == 1.0))
    ++a1_on_time;
  EXPECT_LE(a1_on_time - b_last, 3) << "failover took " << (a1_on_time - b_last) << " periods";
  std::printf("takeover: last A seq %.0f, first B seq %.0f; failover: %ld periods (%.0f ms)\n", seq[b0 - 1], seq[b0],
              a1_on_time - b_last, 1000.0 * static_cast<double>(a1_on_time - b_last) / rate);
  // While B lived, every period was driven by B, or - where B's answer missed
  // the budget - by A's answer to the same period: never a fallback, never a
  // held command while a standby answered.
  long others = 0, first_other = -1;
  for (long k = b0; k <= b_last; ++k)
    if (ctl[k] != 2.0 && !(ctl[k] == 1.0 && on_time[k] == 1.0) && others++ == 0) first_other = k;
  EXPECT_EQ(others, 0) << "rows neither driven by B nor by A's answer in time while B lived, first at " << first_other
                       << ": controller " << (first_other >= 0 ? ctl[first_other] : -1.0);
  long fallbacks = 0;
  for (long k = a0; k < static_cast<long>(fallback.size()); ++k) fallbacks += fallback[k] != 0.0;
  EXPECT_EQ(fallbacks, 0) << "fallback periods while a controller answered";
  // Only A drives after B's death.
  EXPECT_EQ(first_row_with(ctl, 2, b_last + 1), -1);
}

// No live controller: the plant falls back to ua = 0 (valve at null) and
// says so in qcar/status; when a controller appears, it follows it.
TEST(Fallback, NoControllerMeansNullCommandAndStatusSaysSo) {
  TempDir dir("qcar_dds_test_");
  const int domain = qi::private_domain(97);
  qi::load_profiles(QCAR_PROFILES_FILE);
  qi::Participant watcher(domain, qi::Transport::Shm, "fallback_test");
  auto status = watcher.reader<msg::Status, msg::StatusPubSubType>(qi::topic::status, "qcar.status.r");
  const auto rt = std::vector<std::string>{"--timing", "realtime"};
  qi::Process road(bin("qcar-road"), common(domain) + rt, dir / "road.log");
  qi::Process plant(bin("qcar-plant"),
                    common(domain) + std::vector<std::string>{"--timing", "realtime", "--duration", "3", "--out", dir / "sig.csv"},
                    dir / "plant.log");
  bool saw_fallback = false;
  const auto end = std::chrono::steady_clock::now() + 20s;
  msg::Status s;
  while (!saw_fallback && std::chrono::steady_clock::now() < end) {
    status.wait(100ms);
    while (status.take(s))
      if (std::string(s.role()) == "plant" && s.fallback() && s.state() == msg::ProcessState::FALLBACK)
        saw_fallback = true;
  }
  EXPECT_TRUE(saw_fallback) << "no plant status with fallback = true";
  qi::Process ctl(bin("qcar-controller"), common(domain) + rt + std::vector<std::string>{"--id", "7"},
                  dir / "ctl.log");
  ASSERT_EQ(wait_ok(plant, 30s), 0) << slurp(dir / "plant.log");
  wait_ok(ctl, 10s);
  wait_ok(road, 10s);
  const auto d = qcar::recorder::read_measured_csv(dir / "sig.csv");
  const auto& fb = d.col("fallback");
  const auto& ua = d.col("ua");
  const auto& ctlc = d.col("controller");
  ASSERT_EQ(fb[0], 1.0);
  for (std::size_t k = 0; k < fb.size(); ++k)
    if (fb[k] == 1.0) {
      ASSERT_EQ(ua[k], 0.0) << "fallback period " << k << " with ua != 0";
      ASSERT_EQ(ctlc[k], 0.0);
    }
  EXPECT_GE(first_row_with(ctlc, 7), 1) << "the plant never followed the controller that appeared";
}

// A NaN in a received sample is refused with a clear message, counted, and
// the process keeps running: the plant refuses a NaN command (and falls back
// or holds), the controller refuses a NaN measurement and answers the next.
TEST(Rejection, NanCommandAndNanMeasurementAreRefusedAndProcessesKeepRunning) {
  TempDir dir("qcar_dds_test_");
  const int domain = qi::private_domain(131);
  qi::load_profiles(QCAR_PROFILES_FILE);
  const auto tr = qi::Transport::Shm;

  // 1. controller side: this test is the plant.
  {
    qi::Participant fake_plant(domain, tr, "nan_test_plant");
    auto mw = fake_plant.writer<msg::Measurement, msg::MeasurementPubSubType>(
        qi::topic::measurement, qi::endpoint_profile("lockstep", "measurement", true, tr));
    auto cr = fake_plant.reader<msg::ActuatorCommand, msg::ActuatorCommandPubSubType>(
        qi::topic::command, qi::endpoint_profile("lockstep", "command", false, tr));
    qi::Process ctl(bin("qcar-controller"), common(domain) + std::vector<std::string>{"--id", "5", "--stay"},
                    dir / "ctl.log");
    ASSERT_TRUE(mw.wait_matched(1, 20s));
    std::this_thread::sleep_for(200ms);
    msg::Measurement m;
    m.seq(1);
    m.t(0.001);
    m.xb(std::numeric_limits<double>::quiet_NaN());
    mw.write(m);
    // Then a valid one, re-sent like the plant does until it is answered (the
    // controller creates its command writer on its first valid measurement).
    m.seq(2);
    m.t(0.002);
    m.xb(0.001);
    msg::ActuatorCommand c;
    std::vector<std::uint64_t> answered;
    const auto end = std::chrono::steady_clock::now() + 20s;
    while (answered.empty() && std::chrono::steady_clock::now() < end) {
      mw.write(m);
      cr.wait(200ms);
      while (cr.take(c)) answered.push_back(c.seq());
    }
    answered.erase(std::unique(answered.begin(), answered.end()), answered.end());
    ASSERT_EQ(answered, std::vector<std::uint64_t>{2}) << "the NaN measurement must get no answer, the next one must";
    EXPECT_TRUE(std::isfinite(c.ua()));
    EXPECT_TRUE(ctl.running()) << "the controller must keep running";
    ctl.stop();
    EXPECT_NE(slurp(dir / "ctl.log").find("rejected measurement 1: xb = nan"), std::string::npos)
        << slurp(dir / "ctl.log");
  }

  // 2. plant side: this test is a (strong) controller sending NaN commands.
  {
    const int d2 = qi::private_domain(151);
    qi::Participant fake_ctl(d2, tr, "nan_test_controller");
    auto cw = fake_ctl.writer<msg::ActuatorCommand, msg::ActuatorCommandPubSubType>(
        qi::topic::command, qi::endpoint_profile("lockstep", "command", true, tr), 50u);
    auto mr = fake_ctl.reader<msg::Measurement, msg::MeasurementPubSubType>(
        qi::topic::measurement, qi::endpoint_profile("lockstep", "measurement", false, tr));
    qi::Process road(bin("qcar-road"), common(d2), dir / "road2.log");
    qi::Process plant(bin("qcar-plant"),
                      common(d2) + std::vector<std::string>{"--duration", "0.05", "--summary", dir / "sum2.json"},
                      dir / "plant2.log");
    msg::Measurement m;
    std::uint64_t bad_sent = 0;
    const auto end = std::chrono::steady_clock::now() + 40s;
    while (plant.running() && std::chrono::steady_clock::now() < end) {
      mr.wait(50ms);
      while (mr.take(m)) {
        msg::ActuatorCommand c;
        c.seq(m.seq());
        c.t(m.t());
        c.controller(9);
        if (m.seq() % 10 == 3 && bad_sent < 5) {  // a NaN first; the plant re-asks, then a good one
          c.ua(std::numeric_limits<double>::quiet_NaN());
          ++bad_sent;
          cw.write(c);
          continue;
        }
        c.ua(0.0);
        cw.write(c);
      }
    }
    ASSERT_EQ(wait_ok(plant, 10s), 0) << slurp(dir / "plant2.log");
    road.stop();
    const auto sum = nlohmann::json::parse(slurp(dir / "sum2.json"));
    EXPECT_GE(sum["rejected_samples"].get<int>(), 1);
    EXPECT_EQ(sum["periods"].get<int>(), 51);
    EXPECT_NE(slurp(dir / "plant2.log").find("ua = nan is not finite"), std::string::npos) << slurp(dir / "plant2.log");
  }
}

// A malformed scenario is refused by `qcar run` with exit code 2 and a
// message naming the key; an unknown key too.
TEST(Scenario, MalformedScenarioIsRefusedNamingTheKey) {
  TempDir dir("qcar_dds_test_");
  const auto qcar_bin = bin("qcar");
  struct Case {
    const char* text;
    const char* key;
  };
  for (const Case c : {Case{"[run]\nduration = \"long\"\n", "run.duration"},
                       Case{"[run]\nmode = \"active\"\nspeed = 3\n", "run.speed"},
                       Case{"[road]\nprofile = \"iso:Q:100\"\n", "road.profile"},
                       Case{"[[controller]]\nlaw = \"pid\"\n", "controller[0].law"},
                       Case{"[record]\nfiel = \"x.mcap\"\n", "record.fiel"},
                       Case{"[record]\ntopics = [\"qcar/nope\"]\n", "record.topics"},
                       Case{"[record]\nchunk_ms = -5\n", "record.chunk_ms"},
                       Case{"record = 3\n", "record"},
                       Case{"[run\n", "not valid TOML"}}) {
    SCOPED_TRACE(c.text);
    std::ofstream(dir / "bad.toml") << c.text;
    qi::Process p(qcar_bin, {"run", dir / "bad.toml"}, dir / "run.log");
    const int code = wait_ok(p, 20s);
    EXPECT_EQ(code, 2) << slurp(dir / "run.log");
    EXPECT_NE(slurp(dir / "run.log").find(c.key), std::string::npos) << slurp(dir / "run.log");
  }
}

namespace {

namespace mc = qcar::recorder::mcap;

/// The messages of one topic in a recording, decoded with the generated type.
template <class T, class PS>
std::vector<T> recorded(const std::string& file, const std::string& topic) {
  const auto bytes = mc::load_file(file);
  const auto f = mc::read_all(mc::ByteSpan(bytes.data(), bytes.size()), file);
  EXPECT_FALSE(f.scan.truncated) << file << ": " << f.scan.truncation;
  std::set<std::uint16_t> ids;
  for (const auto& [id, ch] : f.channels)
    if (ch.topic == topic) ids.insert(id);
  PS type;
  std::vector<T> out;
  for (const auto& m : f.messages) {
    if (!ids.count(m.channel_id)) continue;
    eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(m.data.size()));
    std::copy(m.data.begin(), m.data.end(), payload.data);
    payload.length = static_cast<std::uint32_t>(m.data.size());
    T sample;
    EXPECT_TRUE(type.deserialize(&payload, &sample)) << topic << " message " << out.size();
    out.push_back(sample);
  }
  return out;
}

std::map<std::string, std::string> recorder_metadata(const std::string& file) {
  const auto bytes = mc::load_file(file);
  const auto f = mc::read_all(mc::ByteSpan(bytes.data(), bytes.size()), file);
  for (const auto& m : f.metadata)
    if (m.name == "qcar.recorder") return m.metadata;
  ADD_FAILURE() << file << ": no qcar.recorder metadata";
  return {};
}

std::uint64_t bits(double x) {
  std::uint64_t b;
  std::memcpy(&b, &x, sizeof b);
  return b;
}

/// Seq 0, 1, 2, ... in order with none missing (repeats of the previous one
/// allowed: the plant asks again while the controller joins); returns how
/// many distinct seqs.
template <class T>
std::uint64_t contiguous_from_zero(const std::vector<T>& v, const char* what) {
  if (v.empty()) {
    ADD_FAILURE() << what << ": none recorded";
    return 0;
  }
  EXPECT_EQ(v.front().seq(), 0u) << what << ": the first sample is missing";
  std::uint64_t distinct = 1;
  for (std::size_t i = 1; i < v.size(); ++i) {
    if (v[i].seq() < v[i - 1].seq() || v[i].seq() > v[i - 1].seq() + 1) {
      ADD_FAILURE() << what << ": seq " << v[i].seq() << " after " << v[i - 1].seq() << " (message " << i << ")";
      return distinct;
    }
    if (v[i].seq() != v[i - 1].seq()) ++distinct;
  }
  return distinct;
}

/// Every seq 0..n-1 present, in order.
template <class T>
void expect_complete_in_order(const std::vector<T>& v, std::uint64_t n, const char* what) {
  EXPECT_EQ(contiguous_from_zero(v, what), n) << what;
}

}  // namespace

// `qcar run` with a [record] table starts
// qcar-recorder before the others and stops it last; the file holds every
// measurement, command and plant state of the run (from seq 0, none lost),
// the measurements equal the plant's signals.csv bit for bit, and the run's
// summary.json names the file with per-topic counts and zero losses.
TEST(Record, QcarRunRecordsEveryMessageOfTheRun) {
  TempDir dir("qcar_dds_test_");
  const int domain = qi::private_domain(171);
  std::ofstream(dir / "rec.toml") << "[run]\nname = \"recorded\"\nduration = 1.2\n"
                                     "[record]\nfile = \"rec.mcap\"\nchunk_ms = 50\n";
  qi::Process run(bin("qcar"), {"run", dir / "rec.toml", "--out", dir / "out", "--domain", std::to_string(domain),
                                "--profiles", QCAR_PROFILES_FILE},
                  dir / "run.log");
  ASSERT_EQ(wait_ok(run, 100s), 0) << slurp(dir / "run.log");
  const std::string file = dir / "out/rec.mcap";
  ASSERT_TRUE(fs::exists(file)) << slurp(dir / "run.log");
  const auto d = qcar::recorder::read_measured_csv(dir / "out/signals.csv");
  const std::uint64_t n = d.rows();
  ASSERT_EQ(n, 1201u);
  const auto meas = recorded<msg::Measurement, msg::MeasurementPubSubType>(file, qi::topic::measurement);
  const auto cmds = recorded<msg::ActuatorCommand, msg::ActuatorCommandPubSubType>(file, qi::topic::command);
  const auto states = recorded<msg::PlantState, msg::PlantStatePubSubType>(file, qi::topic::state);
  expect_complete_in_order(meas, n, "measurements");
  expect_complete_in_order(cmds, n, "commands");
  expect_complete_in_order(states, n, "plant states");
  for (const auto& m : meas) {
    ASSERT_EQ(bits(m.xb()), bits(d.col("xb")[m.seq()])) << "measurement " << m.seq();
    ASSERT_EQ(bits(m.ab()), bits(d.col("ab")[m.seq()])) << "measurement " << m.seq();
  }
  for (const auto& c : cmds) ASSERT_EQ(bits(c.ua()), bits(d.col("ua")[c.seq()])) << "command " << c.seq();
  const auto md = recorder_metadata(file);
  const auto sum = nlohmann::json::parse(slurp(dir / "out/summary.json"));
  ASSERT_TRUE(sum.contains("recording")) << sum.dump(2);
  const auto& rec = sum["recording"];
  EXPECT_EQ(rec["file"].get<std::string>(), fs::absolute(file).string());
  EXPECT_EQ(rec["lost"].get<int>(), 0);
  for (const char* t : {qi::topic::measurement, qi::topic::command, qi::topic::state, qi::topic::road}) {
    SCOPED_TRACE(t);
    const auto& jt = rec["topics"][t];
    EXPECT_EQ(jt["seq_gaps"].get<int>(), 0);
    EXPECT_EQ(jt["dds_sample_lost"].get<int>(), 0);
    EXPECT_EQ(jt["lost"].get<int>(), 0);
    EXPECT_EQ(std::to_string(jt["messages"].get<std::uint64_t>()), md.at(std::string(t) + ".messages"));
  }
  EXPECT_EQ(rec["topics"][qi::topic::measurement]["messages"].get<std::uint64_t>(), meas.size());
  std::printf("recorded: %zu measurements, %zu commands, %zu states for %llu periods; %s messages in %s bytes\n",
              meas.size(), cmds.size(), states.size(), static_cast<unsigned long long>(n),
              std::to_string(rec["messages"].get<std::uint64_t>()).c_str(),
              std::to_string(rec["bytes"].get<std::uint64_t>()).c_str());
  const auto text = slurp(dir / "run.log");
  EXPECT_NE(text.find("recording           " + file), std::string::npos) << text;
  EXPECT_NE(text.find("qcar/measurement"), std::string::npos) << text;
}

namespace {

struct LockstepRun {
  qi::Process road, ctl, plant;
  LockstepRun(int domain, const TempDir& dir, double duration, const std::vector<std::string>& extra = {})
      : road(bin("qcar-road"), common(domain) + extra, dir / "road.log"),
        ctl(bin("qcar-controller"), common(domain) + extra, dir / "controller.log"),
        plant(bin("qcar-plant"),
              common(domain) + extra +
                  std::vector<std::string>{"--duration", std::to_string(duration), "--out", dir / "sig.csv",
                                           "--summary", dir / "sum.json"},
              dir / "plant.log") {}
};

/// A recorder too slow for lockstep: at most 16 samples per topic per
/// wake-up, 50 ms pause after every wake-up (at most ~320 samples/s per
/// topic), a small requested history (raised to the writers' 1024).
qi::Process slow_recorder(int domain, const TempDir& dir, const std::string& file,
                          const std::vector<std::string>& extra = {}) {
  return qi::Process(bin("qcar-recorder"),
                     common(domain) + extra + std::vector<std::string>{"--out", file, "--history", "16", "--take-max", "16",
                                                               "--batch-us", "50000", "--topics",
                                                               "qcar/measurement,qcar/state"},
                     dir / "recorder.log");
}

bool wait_ready(const TempDir& dir, qi::Process& rec) {
  const auto end = std::chrono::steady_clock::now() + 30s;
  while (std::chrono::steady_clock::now() < end && rec.running()) {
    if (slurp(dir / "recorder.log").find("qcar-recorder: ready:") != std::string::npos) return true;
    std::this_thread::sleep_for(10ms);
  }
  return false;
}

/// With `rec` started: waits for its ready line, runs road + controller +
/// plant (lockstep) for `duration` s, then stops the recorder last (SIGTERM).
void run_recorded(int domain, const TempDir& dir, qi::Process& rec, double duration) {
  ASSERT_TRUE(wait_ready(dir, rec)) << slurp(dir / "recorder.log");
  LockstepRun run(domain, dir, duration);
  ASSERT_EQ(wait_ok(run.plant, 90s), 0) << slurp(dir / "plant.log");
  wait_ok(run.ctl, 10s);
  wait_ok(run.road, 10s);
  rec.signal(SIGTERM);
  ASSERT_EQ(wait_ok(rec, 20s), 130) << slurp(dir / "recorder.log");  // stopped by a signal, file complete
}

}  // namespace

// Lockstep: a recorder slower than the
// loop back-pressures it (KEEP_ALL writers wait for its acknowledgements)
// instead of losing samples: every measurement and state reaches the file,
// none lost, and the loop goes at the recorder's pace. At its end the plant
// waits (bounded, reported) until the recorder has acknowledged the last
// sample. It could lose a block:
// when the recorder's readers matched the plant's writers after their first
// samples, Fast DDS sent it the writers' history at once, and the part its
// 16-sample KEEP_ALL reader refused was lost (a recorder started 0.4 s
// late lost 1007 of 1024). The recorder now sizes a reliable reader to at
// least the writer's history, so the replay always fits.
TEST(Record, SlowRecorderBackPressuresLockstepWithoutLoss) {
  TempDir dir("qcar_dds_test_");
  const int domain = qi::private_domain(181);
  auto rec = slow_recorder(domain, dir, dir / "slow.mcap");
  ASSERT_NO_FATAL_FAILURE(run_recorded(domain, dir, rec, 3.0));
  const auto sum = nlohmann::json::parse(slurp(dir / "sum.json"));
  const auto meas = recorded<msg::Measurement, msg::MeasurementPubSubType>(dir / "slow.mcap", qi::topic::measurement);
  const auto states = recorded<msg::PlantState, msg::PlantStatePubSubType>(dir / "slow.mcap", qi::topic::state);
  const auto nm = contiguous_from_zero(meas, "measurements");
  const auto ns = contiguous_from_zero(states, "plant states");
  const auto md = recorder_metadata(dir / "slow.mcap");
  EXPECT_EQ(md.at("qcar/measurement.seq_gaps"), "0");
  EXPECT_EQ(md.at("qcar/measurement.dds_sample_lost"), "0");
  EXPECT_EQ(md.at("qcar/state.seq_gaps"), "0");
  EXPECT_EQ(md.at("qcar/state.dds_sample_lost"), "0");
  const double steps_per_s = sum["steps_per_s"].get<double>();
  std::printf("slow recorder (<= ~320 samples/s per topic): plant loop %.3f s (%.0f steps/s), then %.2f s until "
              "acknowledged; recorded %llu measurements, %llu states of 3001 periods\n",
              sum["wall_s"].get<double>(), steps_per_s, sum["drain_s"].get<double>(),
              static_cast<unsigned long long>(nm), static_cast<unsigned long long>(ns));
  EXPECT_TRUE(sum["drain_acked"].get<bool>());
  // Held back to the recorder's pace: at most 2048 samples in flight (the
  // writer's 1024 unacknowledged, the recorder's 1024 untaken) and at most
  // 320 taken per second, 3001 periods take at least (3001 - 2048) / 320 =
  // 2.98 s; unrecorded, this loop takes about 0.4 s.
  EXPECT_GT(sum["wall_s"].get<double>(), 2.5);
  // and nothing missing: the plant drains its writers' history before it exits.
  EXPECT_EQ(nm, 3001u);
  EXPECT_EQ(ns, 3001u);
}

// A recorder SIGKILLed while it holds the lockstep loop back does not hang
// the plant: its participant's lease (250 ms) expires, the writers stop
// waiting for it, and the run completes with every period. Over UDP, as the
// other SIGKILL tests: in Fast DDS 2.9 the shared-memory port a SIGKILLed
// participant leaves behind can cut a live peer's data path (here the
// road's samples to the plant, which then waited for its next road sample).
// A recorder started by hand into a running lockstep run (past period 3000)
// names exactly what it did not record: the periods before its first one
// (written before it joined, no longer held) and every period missing after
// it (its count equals the periods missing in the file); and it ends with the run by itself (the plant's status
// FINISHED). How much a late recorder misses is printed, not bounded: Fast
// DDS 2.9 loses part of the history replayed to a reader that matches late,
// so completeness is not what this test can require yet.
TEST(Record, LateRecorderNamesExactlyWhatItMissedAndEndsWithTheRun) {
  TempDir dir("qcar_dds_test_");
  const int domain = qi::private_domain(177);
  qi::load_profiles(QCAR_PROFILES_FILE);
  qi::Participant watcher(domain, qi::Transport::Shm, "late_test");
  auto status = watcher.reader<msg::Status, msg::StatusPubSubType>(qi::topic::status, "qcar.status.r");
  LockstepRun run(domain, dir, 20.0);
  std::uint64_t joined_at = 0;
  msg::Status s;
  ASSERT_TRUE(eventually(
      [&] {
        status.wait(20ms);
        while (status.take(s))
          if (std::string(s.role()) == "plant" && s.seq() > 3000) joined_at = s.seq();
        return joined_at > 0;
      },
      60s))
      << slurp(dir / "plant.log");
  const std::string file = dir / "late.mcap";
  qi::Process rec(bin("qcar-recorder"), common(domain) + std::vector<std::string>{"--out", file}, dir / "recorder.log");
  ASSERT_EQ(wait_ok(run.plant, 90s), 0) << slurp(dir / "plant.log");
  EXPECT_EQ(wait_ok(rec, 10s), 0) << "the recorder did not end with the run\n" << slurp(dir / "recorder.log");
  wait_ok(run.ctl, 10s);
  wait_ok(run.road, 10s);
  const auto meas = recorded<msg::Measurement, msg::MeasurementPubSubType>(file, qi::topic::measurement);
  ASSERT_FALSE(meas.empty()) << slurp(dir / "recorder.log");
  std::set<std::uint64_t> seqs;
  for (const auto& m : meas) seqs.insert(m.seq());
  const std::uint64_t first = *seqs.begin(), last = *seqs.rbegin();
  const std::uint64_t missing = last - first + 1 - seqs.size();
  EXPECT_GT(first, 0u) << "the recorder joined late: period 0 cannot be in it";
  EXPECT_EQ(last, 20000u);
  const std::string log = slurp(dir / "recorder.log");
  EXPECT_NE(log.find("periods 0-" + std::to_string(first - 1) + " not recorded"), std::string::npos) << log;
  // Its accounting in the file: the periods it jumped over after its first
  // (a plant never skips a measurement in lockstep: each jump is a loss; a
  // re-sent measurement is counted apart, as seq_backwards).
  const auto md = recorder_metadata(file);
  EXPECT_EQ(md.at("qcar/measurement.seq_skips"), std::to_string(missing)) << log;
  EXPECT_EQ(md.at("qcar/measurement.first_period"), std::to_string(first)) << log;
  EXPECT_NE(log.find("said FINISHED: recording ended with the run"), std::string::npos) << log;
  std::printf("late recorder: joined near period %llu, recorded periods %llu-%llu, %llu missing in between (%zu "
              "measurements)\n",
              static_cast<unsigned long long>(joined_at), static_cast<unsigned long long>(first),
              static_cast<unsigned long long>(last), static_cast<unsigned long long>(missing), meas.size());
}

TEST(Record, SigkilledRecorderDoesNotHangTheLockstepPlant) {
  TempDir dir("qcar_dds_test_");
  const int domain = qi::private_domain(191);
  const std::vector<std::string> udp{"--transport", "udp"};
  auto rec = slow_recorder(domain, dir, dir / "killed.mcap", udp);
  ASSERT_TRUE(wait_ready(dir, rec)) << slurp(dir / "recorder.log");
  LockstepRun run(domain, dir, 3.0, udp);
  std::this_thread::sleep_for(1500ms);
  ASSERT_TRUE(run.plant.running()) << "the slow recorder did not hold the plant back";
  rec.signal(SIGKILL);
  const auto killed = std::chrono::steady_clock::now();
  ASSERT_EQ(wait_ok(run.plant, 60s), 0) << slurp(dir / "plant.log");
  const double after = std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count();
  wait_ok(run.ctl, 10s);
  wait_ok(run.road, 10s);
  const auto sum = nlohmann::json::parse(slurp(dir / "sum.json"));
  EXPECT_EQ(sum["periods"].get<int>(), 3001);
  EXPECT_FALSE(sum["interrupted"].get<bool>());
  std::printf("plant finished %.3f s after the recorder was killed (%d periods)\n", after, sum["periods"].get<int>());
  // The killed recorder's file is readable up to its last complete chunk.
  const auto bytes = mc::load_file(dir / "killed.mcap");
  EXPECT_NO_THROW(mc::read_all(mc::ByteSpan(bytes.data(), bytes.size()), dir / "killed.mcap"));
}

// replaying the recorded measurements into a fresh,
// unchanged qcar-controller reproduces the recorded commands bit for bit.
// 1. a lockstep run (road, PA controller, active plant over the step at
//    1 s) recorded by qcar-recorder; 2. qcar-replay of its qcar/measurement
//    (reliable lockstep QoS, as fast as possible: KEEP_ALL readers and
//    writers deliver every one, in order) into a new qcar-controller while a
//    second qcar-recorder records its qcar/command.
TEST(Replay, ControllerAnswersReplayedMeasurementsWithTheRecordedCommandsBitForBit) {
  TempDir dir("qcar_dds_test_");
  const int domain = qi::private_domain(201);
  const std::string first = dir / "run.mcap", second = dir / "replayed.mcap";
  {
    qi::Process rec(bin("qcar-recorder"),
                    common(domain) + std::vector<std::string>{"--out", first, "--topics", "qcar/measurement,qcar/command"},
                    dir / "recorder.log");
    ASSERT_NO_FATAL_FAILURE(run_recorded(domain, dir, rec, 1.6));
  }
  const int d2 = qi::private_domain(211);
  {
    qi::Process rec(bin("qcar-recorder"),
                    common(d2) + std::vector<std::string>{"--out", second, "--topics", "qcar/command"},
                    dir / "recorder.log");
    ASSERT_TRUE(wait_ready(dir, rec)) << slurp(dir / "recorder.log");
    qi::Process ctl(bin("qcar-controller"), common(d2), dir / "controller2.log");
    qi::Process rep(bin("qcar-replay"),
                    common(d2) + std::vector<std::string>{first, "--topics", "qcar/measurement",
                                                          "--as-fast-as-possible", "--wait-readers", "1"},
                    dir / "replay.log");
    ASSERT_EQ(wait_ok(rep, 60s), 0) << slurp(dir / "replay.log");
    // Until the last command is recorded (the controller answers after the replay ends).
    const auto original = recorded<msg::Measurement, msg::MeasurementPubSubType>(first, qi::topic::measurement);
    ASSERT_FALSE(original.empty());
    std::this_thread::sleep_for(1s);
    EXPECT_TRUE(ctl.running()) << slurp(dir / "controller2.log");
    ctl.signal(SIGTERM);
    wait_ok(ctl, 10s);
    rec.signal(SIGTERM);
    ASSERT_EQ(wait_ok(rec, 20s), 130) << slurp(dir / "recorder.log");
  }
  const auto meas = recorded<msg::Measurement, msg::MeasurementPubSubType>(first, qi::topic::measurement);
  const auto want = recorded<msg::ActuatorCommand, msg::ActuatorCommandPubSubType>(first, qi::topic::command);
  const auto got = recorded<msg::ActuatorCommand, msg::ActuatorCommandPubSubType>(second, qi::topic::command);
  expect_complete_in_order(meas, 1601, "recorded measurements");
  expect_complete_in_order(want, 1601, "recorded commands");
  expect_complete_in_order(got, 1601, "commands answering the replay");
  // One answer per seq (repeats answer a repeated measurement with the same command).
  std::map<std::uint64_t, const msg::ActuatorCommand*> ref;
  for (const auto& c : want) ref.emplace(c.seq(), &c);
  std::size_t compared = 0, nonzero = 0;
  for (const auto& c : got) {
    const auto it = ref.find(c.seq());
    ASSERT_NE(it, ref.end()) << "command " << c.seq() << " answers no recorded measurement";
    ASSERT_EQ(bits(c.ua()), bits(it->second->ua()))
        << "command " << c.seq() << ": ua " << c.ua() << " vs recorded " << it->second->ua();
    ASSERT_EQ(bits(c.t()), bits(it->second->t())) << "command " << c.seq();
    ++compared;
    if (c.ua() != 0) ++nonzero;
  }
  std::printf("replay: %zu commands compared bit for bit with the recording (%zu recorded, %zu non-zero ua)\n",
              compared, want.size(), nonzero);
  // The step comes at 1 s: from then on the law acts (ua != 0 on every period).
  EXPECT_GE(nonzero, 550u) << "the comparison means something only if the law acts";
}

// A recording that cannot be written fails `qcar run` at once, before any
// other process is started, with the recorder's reason.
TEST(Record, UnwritableFileFailsTheRunBeforeTheOthersStart) {
  TempDir dir("qcar_dds_test_");
  qi::Process run(bin("qcar"), {"run", "--record", dir / "no/such/dir/x.mcap", "--out", dir / "out", "--domain",
                                std::to_string(qi::private_domain(221)), "--profiles", QCAR_PROFILES_FILE},
                  dir / "run.log");
  EXPECT_EQ(wait_ok(run, 30s), 1) << slurp(dir / "run.log");
  const auto text = slurp(dir / "run.log");
  EXPECT_NE(text.find("cannot create"), std::string::npos) << text;
  EXPECT_NE(text.find("before it was ready"), std::string::npos) << text;
  EXPECT_FALSE(fs::exists(dir / "out/plant.log")) << "the plant was started";
  EXPECT_FALSE(fs::exists(dir / "out/road.log")) << "the road was started";
}

// `qcar latency --json` prints every figure the issue names,
// in lockstep (back to back) and in real time, with consistent statistics.
// Small sample counts: this checks the figures are there and sane, not how
// fast this machine is (the benchmark is `qcar latency` itself).
TEST(Latency, JsonHasEveryFigureInBothModes) {
  TempDir dir("qcar_dds_test_");
  for (const std::string timing : {"lockstep", "realtime_reliable"}) {
    SCOPED_TRACE("--timing " + timing);
    const std::string out = dir / ("latency_" + timing + ".json");
    qi::Process p(bin("qcar"),
                  {"latency", "--timing", timing, "--rate", "500", "--samples", "300", "--json", "--profiles",
                   QCAR_PROFILES_FILE, "--raw", dir / ("raw_" + timing + ".csv")},
                  out);
    ASSERT_EQ(wait_ok(p, 100s), 0) << slurp(out);
    // The log holds stdout and stderr: the JSON object runs from the first "{" line to the last "}" line.
    const std::string text = slurp(out);
    const auto start = text.find("{\n"), end = text.rfind("\n}");
    ASSERT_TRUE(start != std::string::npos && end != std::string::npos && end > start) << text;
    const auto j = nlohmann::json::parse(text.substr(start, end + 2 - start));
    for (const char* key : {"loop", "ping_pong", "udp_floor"}) {
      SCOPED_TRACE(key);
      const auto& r = j.at(key).at("rtt_us");
      const double mn = r.at("min"), p50 = r.at("p50"), p90 = r.at("p90"), p99 = r.at("p99"), p999 = r.at("p999"),
                   mx = r.at("max");
      EXPECT_GT(mn, 0.0);
      EXPECT_LE(mn, p50);
      EXPECT_LE(p50, p90);
      EXPECT_LE(p90, p99);
      EXPECT_LE(p99, p999);
      EXPECT_LE(p999, mx);
      EXPECT_GT(r.at("n").get<int>(), 100);  // of 300: a few may miss or be the first/last
    }
    for (const char* leg : {"road_to_plant", "plant_to_controller", "controller_law", "controller_to_plant"})
      EXPECT_GT(j.at("loop").at("legs_us").at(leg).at("p50").get<double>(), 0.0) << leg;
    // The loop goes through the controller and back: its round trip is the sum of its legs.
    const auto& legs = j.at("loop").at("legs_us");
    EXPECT_GE(j["loop"]["rtt_us"]["max"].get<double>(),
              legs["plant_to_controller"]["min"].get<double>() + legs["controller_to_plant"]["min"].get<double>());
    if (timing == "lockstep") {
      EXPECT_GT(j.at("loop").at("steps_per_s").get<double>(), 0.0);
      EXPECT_GE(j["loop"]["step_us"]["p50"].get<double>(), j["loop"]["rtt_us"]["min"].get<double>());
      EXPECT_GT(j.at("ratios").at("step_over_ping_pong_p50").get<double>(), 0.0);
    } else {
      const auto misses = j.at("deadline_misses").get<std::size_t>();
      EXPECT_LE(j.at("loop").at("deadline_misses_not_in_floor").get<std::size_t>(), misses);
      EXPECT_TRUE(j.contains("floor_misses"));
      EXPECT_LE(j.at("ping_pong").at("deadline_misses_not_in_floor").get<std::size_t>(),
                j.at("ping_pong").at("deadline_misses").get<std::size_t>());
    }
    // --raw exports every sample of the three measurements.
    const std::string raw = slurp(dir / ("raw_" + timing + ".csv"));
    for (const char* kind : {"\nloop,", "\nping_pong,", "\nudp_floor,"}) EXPECT_NE(raw.find(kind), std::string::npos) << kind;
  }
}
