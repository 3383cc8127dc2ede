// Across hosts: the real qcar processes, each in a network
// namespace of its own (qcar::hosts), over UDP, with faults injected by
// iptables inside the namespaces and link down/up. As root; none skips: a
// test that cannot make hosts fails and says why.
//
// Lockstep runs are compared bit for bit with the in-process run (as
// dds_integration_test does); the recorder's file, exported to the
// measured-data CSV, is compared with it too (every period recorded).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "qcar/config/load.h"
#include "qcar/hosts/hosts.h"
#include "qcar/idl/dds.h"
#include "qcar/idl/discovery.h"
#include "qcar/idl/launch.h"
#include "qcar/recorder/mcap.h"
#include "qcar/recorder/measured_csv.h"
#include "qcar/sim/closed_loop.h"

namespace qi = qcar::idl;
namespace qh = qcar::hosts;
namespace fs = std::filesystem;
using namespace std::chrono_literals;

#include "qcar/test/support.h"
#include "qcar/test/bitwise.h"

using namespace qcar::test;

namespace {

std::string ip_path() {
  for (const char* p : {"/usr/sbin/ip", "/sbin/ip", "/usr/bin/ip", "/bin/ip"})
    if (access(p, X_OK) == 0) return p;
  return "ip";
}

/// A network with one host per process and the run's profile copy.
struct Net {
  TempDir& dir;
  std::unique_ptr<qh::Network> net;
  std::string profiles;
  int domain = 0;
  Net(TempDir& d, std::vector<std::string> hosts, qi::Discovery disc = qi::Discovery::Multicast) : dir(d) {
    const auto why = qh::unavailable_reason();
    if (!why.empty()) throw qh::HostsError("test hosts cannot be made on this machine: " + why);
    net = std::make_unique<qh::Network>(hosts);
    qi::DiscoverySettings ds;
    ds.mode = disc;
    for (const auto& h : net->hosts()) ds.peers.push_back(h.ip);
    profiles = dir / "profiles.xml";
    qi::write_discovery_profiles(QCAR_PROFILES_FILE, profiles, ds);
    // Each host is its own network stack: no domain is shared with the rest
    // of the machine; still a private one, as every DDS test uses.
    domain = 1 + getpid() % 200;
  }
  /// The UDP ports of DDS user traffic on every host (unicast, participant
  /// ids 0..3: 7400 + 250 d + 11 + 2 i). Loss on these spares discovery and
  /// liveliness (metatraffic ports): a lockstep plant takes a controller or a
  /// road it has not matched within 1 s for dead, and Fast
  /// DDS repairs a lost discovery message only at its builtin heartbeat (3 s),
  /// so loss during discovery would be a dead peer, not a lossy link. The
  /// data, its heartbeats and its acknowledgements all go to these ports.
  std::vector<int> data_ports() const {
    std::vector<int> v;
    for (int i = 0; i < 4; ++i) v.push_back(7400 + 250 * domain + 11 + 2 * i);
    return v;
  }
  std::vector<std::string> common() const {
    return {"--domain", std::to_string(domain), "--profiles", profiles, "--transport", "udp"};
  }
  qi::Process spawn(const std::string& host, const std::string& exe, const std::vector<std::string>& args) const {
    const auto argv = net->exec_argv(host, bin(exe), args);
    return qi::Process(ip_path(), std::vector<std::string>(argv.begin() + 1, argv.end()), dir / (host + ".log"));
  }
};

int wait_ok(qi::Process& p, std::chrono::milliseconds timeout, const std::string& what) {
  auto c = p.wait(timeout);
  if (!c) {
    ADD_FAILURE() << what << " did not exit within " << timeout.count() << " ms";
    return p.stop();
  }
  return *c;
}

/// After the plant: a controller or road ends by itself when it sees the
/// plant's FINISHED status. Under loss the plant may exit before that status
/// is repaired (its exit does not wait for acknowledgements,
/// the plant's); then SIGTERM ends it, and it must end cleanly (code 0).
int end_after_plant(qi::Process& p, const std::string& what) {
  if (auto c = p.wait(5s)) return *c;
  std::cout << "[ note ] " << what << " had not seen the plant's FINISHED 5 s after it: SIGTERM\n";
  p.signal(SIGTERM);
  const int c = wait_ok(p, 15s, what);
  return c == 130 ? 0 : c;  // 130: "stopped by a signal", a clean end too (the one-CLI exit codes)
}

/// 130 is a clean end after SIGTERM (the one-CLI exit codes).
int clean(int code) { return code == 130 ? 0 : code; }

bool wait_ready(const std::string& log, qi::Process& rec) {
  const auto end = std::chrono::steady_clock::now() + 30s;
  while (std::chrono::steady_clock::now() < end) {
    if (slurp(log).find("qcar-recorder: ready:") != std::string::npos) return true;
    if (!rec.running()) return false;
    std::this_thread::sleep_for(10ms);
  }
  return false;
}

qcar::sim::ClosedLoopResult reference(double duration) {
  qcar::sim::ClosedLoopScenario sc;
  sc.params = qcar::config::reference_params();
  sc.road = qcar::road::RoadSpec::parse("step");
  sc.controller = "pa";
  sc.duration = duration;
  return qcar::sim::run_closed_loop(sc);
}

/// Runs `qcar args...` to completion; exit code, stdout in `out`.
int run_qcar(const std::vector<std::string>& args, const std::string& log, std::string& out,
             std::chrono::seconds timeout, const std::function<void(qi::Process&)>& during = {}) {
  qi::Process p(bin("qcar"), args, log);
  if (during) during(p);
  const auto c = p.wait(timeout);
  out = slurp(log);
  if (!c) {
    ADD_FAILURE() << "qcar " << args.front() << " did not end within " << timeout.count() << " s";
    return p.stop();
  }
  return *c;
}

// ------------------------------------------------------------ lockstep under faults

struct LockstepResult {
  double steps_per_s = 0;
  std::uint64_t periods = 0;
};

/// A lockstep run of `duration` s with road, controller, plant and recorder
/// each on a host; `faults` is called once every process runs.
LockstepResult lockstep_run(TempDir& dir, double duration, const std::function<void(qh::Network&, Net&)>& faults,
                            const std::function<void(qh::Network&, qi::Process&)>& during = {},
                            const std::vector<std::string>& plant_extra = {},
                            const std::vector<std::string>& serving_extra = {}) {
  LockstepResult r;
  Net n(dir, {"road", "controller", "plant", "recorder"});
  const auto rec_log = dir / "recorder.log";
  qi::Process rec = n.spawn("recorder", "qcar-recorder",
                            n.common() + std::vector<std::string>{"--timing", "lockstep", "--out", dir / "run.mcap"});
  EXPECT_TRUE(wait_ready(rec_log, rec)) << slurp(rec_log);
  faults(*n.net, n);
  qi::Process road = n.spawn("road", "qcar-road", n.common() + std::vector<std::string>{"--road", "step"} + serving_extra);
  qi::Process ctl = n.spawn("controller", "qcar-controller",
                            n.common() + std::vector<std::string>{"--law", "pa"} + serving_extra);
  qi::Process plant = n.spawn("plant", "qcar-plant",
                              n.common() +
                                  std::vector<std::string>{"--duration", fmt::format("{}", duration), "--out",
                                                           dir / "sig.csv", "--summary", dir / "sum.json"} +
                                  plant_extra);
  // `during`: faults at wall times while the plant runs, in a thread joined
  // before the hosts go (an exception there fails the test).
  std::string during_error;
  std::thread injector;
  if (during)
    injector = std::thread([&] {
      try {
        during(*n.net, plant);
      } catch (const std::exception& e) {
        during_error = e.what();
      }
    });
  EXPECT_EQ(wait_ok(plant, 100s, "qcar-plant"), 0) << slurp(dir / "plant.log");
  if (injector.joinable()) injector.join();
  EXPECT_EQ(during_error, "");
  EXPECT_EQ(end_after_plant(ctl, "qcar-controller"), 0) << slurp(dir / "controller.log");
  EXPECT_EQ(end_after_plant(road, "qcar-road"), 0) << slurp(dir / "road.log");
  rec.signal(SIGTERM);  // its normal stop: 130 ("stopped by a signal", the file closed) or 0
  EXPECT_EQ(clean(wait_ok(rec, 30s, "qcar-recorder")), 0) << slurp(rec_log);
  if (::testing::Test::HasFailure()) return r;
  const auto sum = nlohmann::json::parse(slurp(dir / "sum.json"));
  r.steps_per_s = sum.value("steps_per_s", 0.0);
  r.periods = sum.value("periods", std::uint64_t{0});
  const auto ref = reference(duration);
  compare_bitwise(ref, qcar::recorder::read_measured_csv(dir / "sig.csv"), "plant signals.csv");
  // The recorder on its own host: every period, bit for bit. Its file is
  // decoded by `qcar record cat` (JSON lines; doubles printed round-trip
  // exact); a measurement the plant wrote again while it waited appears
  // twice, equal, and counts once.
  std::string out;
  EXPECT_EQ(run_qcar({"record", "cat", dir / "run.mcap", "--topics", "qcar/measurement"}, dir / "cat.log", out, 60s), 0)
      << out.substr(0, 2000);
  std::map<std::int64_t, nlohmann::json> by_seq;
  std::size_t repeats_differing = 0;
  std::istringstream in(out);
  for (std::string l; std::getline(in, l);) {
    if (l.empty() || l[0] != '{') continue;
    const auto j = nlohmann::json::parse(l).at("data");
    const auto seq = j.at("seq").get<std::int64_t>();
    if (auto it = by_seq.find(seq); it != by_seq.end()) {
      if (it->second != j) ++repeats_differing;
    } else {
      by_seq[seq] = j;
    }
  }
  EXPECT_EQ(repeats_differing, 0u);
  EXPECT_EQ(by_seq.size(), ref.samples.size()) << "periods recorded vs periods run";
  std::size_t differ = 0, missing = 0;
  for (std::size_t k = 0; k < ref.samples.size(); ++k) {
    const auto it = by_seq.find(static_cast<std::int64_t>(k));
    if (it == by_seq.end()) {
      ++missing;
      continue;
    }
    const auto& m = it->second;
    const auto& s = ref.samples[k].sensors;
    if (m.at("t").get<double>() != s.t || m.at("xr").get<double>() != s.xr || m.at("xb").get<double>() != s.xb ||
        m.at("xw").get<double>() != s.xw || m.at("ab").get<double>() != s.ab || m.at("vb").get<double>() != s.vb ||
        m.at("vw").get<double>() != s.vw || m.at("fhyd").get<double>() != s.fhyd)
      ++differ;
  }
  EXPECT_EQ(missing, 0u) << "periods missing from the recording";
  EXPECT_EQ(differ, 0u) << "recorded measurements that differ from the in-process run";
  return r;
}

}  // namespace

// Baseline for the figures: the same run with no fault.
TEST(HostsLockstep, NoFaultEqualsSimulate) {
  TempDir dir("qcar_hosts_test_");
  const auto r = lockstep_run(dir, 1.2, [](qh::Network&, Net&) {});
  std::cout << fmt::format("[ figure ] lockstep across hosts, no fault: {:.0f} steps/s ({} periods)\n", r.steps_per_s,
                           r.periods);
  RecordProperty("steps_per_s", fmt::format("{:.0f}", r.steps_per_s));
}

// 20 % random loss on every path of the loop and on the recorder's link (of
// the data: Net::data_ports()).
TEST(HostsLockstep, Under20PercentLossEqualsSimulateAndRecordsEveryPeriod) {
  TempDir dir("qcar_hosts_test_");
  std::vector<qh::Fault> f;
  const auto r = lockstep_run(dir, 1.2, [&](qh::Network& net, Net& n) {
    f.push_back(net.loss("plant", "controller", 0.20, n.data_ports()));
    f.push_back(net.loss("plant", "road", 0.20, n.data_ports()));
    f.push_back(net.link_loss("recorder", 0.20, n.data_ports()));
  });
  std::cout << fmt::format("[ figure ] lockstep across hosts, 20 % loss: {:.0f} steps/s ({} periods)\n",
                           r.steps_per_s, r.periods);
  RecordProperty("steps_per_s", fmt::format("{:.0f}", r.steps_per_s));
}

// 5 % random loss plant <-> controller and bursts (60 ms dropped every 300 ms)
// plant <-> road.
TEST(HostsLockstep, Under5PercentAndBurstLossEqualsSimulate) {
  TempDir dir("qcar_hosts_test_");
  std::vector<qh::Fault> f;
  const auto r = lockstep_run(dir, 1.2, [&](qh::Network& net, Net& n) {
    f.push_back(net.loss("plant", "controller", 0.05, n.data_ports()));
    f.push_back(net.burst_loss("plant", "road", 60ms, 240ms, n.data_ports()));
  });
  std::cout << fmt::format("[ figure ] lockstep across hosts, 5 % + burst loss: {:.0f} steps/s\n", r.steps_per_s);
}

/// 5 % loss plant <-> road and plant <-> controller: keeps a 2 s lockstep run
/// going long enough for faults at wall times inside it.
std::function<void(qh::Network&, Net&)> slowed_by_loss(std::vector<qh::Fault>& f) {
  return [&f](qh::Network& net, Net& n) {
    f.push_back(net.loss("plant", "road", 0.05, n.data_ports()));
    f.push_back(net.loss("plant", "controller", 0.05, n.data_ports()));
  };
}

/// 1 s into the run, `host`'s link down for 1 s, and 0.3 s after it is back;
/// `running`: the plant still ran when the link went down.
void link_down_one_second(qh::Network& net, qi::Process& plant, const std::string& host, bool& running) {
  std::this_thread::sleep_for(1000ms);
  running = kill(plant.pid(), 0) == 0;  // no waitpid here: the main thread reaps
  auto down = net.link_down_for(host, 1000ms);
  std::this_thread::sleep_for(1300ms);
}

// The controller's own link down for 1 s mid-run and back, with the plant
// told to ride out up to 4 s without a live controller (--dead-after 4; the
// default, 1 s, names the controller dead instead - item 5), and the road and
// the controller told the same of the plant (their --dead-after): the plant
// waits, asks again, and when the link is back the controller is found
// again and answers; the run still equals the in-process one bit for bit.
TEST(HostsLockstep, ControllerLinkDownOneSecondRiddenOutWithDeadAfter) {
  TempDir dir("qcar_hosts_test_");
  std::vector<qh::Fault> f;
  bool running_at_down = false;
  const auto r = lockstep_run(
      dir, 2.0, slowed_by_loss(f),
      [&](qh::Network& net, qi::Process& plant) { link_down_one_second(net, plant, "controller", running_at_down); },
      {"--dead-after", "4"}, {"--dead-after", "4"});
  EXPECT_TRUE(running_at_down) << "the run ended before the link went down";
  std::cout << fmt::format("[ figure ] lockstep across hosts, controller link down 1 s: {:.0f} steps/s\n",
                           r.steps_per_s);
}

// The recorder's link down for 1 s mid-run and back (the loop goes on; the
// recorder's reliable readers get every sample repaired when it returns),
// then a 150 ms partition of controller and plant (the loop waits and
// resumes). A partition longer than the plant's --dead-after (1 s), or the
// controller's link down that long, is a dead controller for a lockstep
// plant; with a longer
// --dead-after it is ridden out (above); real time survives a 1 s one
// (HostsRealtime). The run equals the in-process one, and the recording
// holds every period.
TEST(HostsLockstep, LinkDownOneSecondAndPartitionThenResumesEqualsSimulate) {
  TempDir dir("qcar_hosts_test_");
  std::vector<qh::Fault> f;
  bool running_at_down = false, running_at_cut = false;
  const auto r = lockstep_run(dir, 2.0, slowed_by_loss(f), [&](qh::Network& net, qi::Process& plant) {
    link_down_one_second(net, plant, "recorder", running_at_down);
    running_at_cut = kill(plant.pid(), 0) == 0;
    auto cut = net.partition("controller", "plant");
    std::this_thread::sleep_for(150ms);
  });
  EXPECT_TRUE(running_at_down) << "the run ended before the link went down";
  EXPECT_TRUE(running_at_cut) << "the run ended before the partition";
  std::cout << fmt::format("[ figure ] lockstep across hosts, 5 % loss, recorder link down 1 s, partition 150 ms: {:.0f} steps/s\n",
                           r.steps_per_s);
}

// ------------------------------------------------------------ real time under faults

// Real time at 1 kHz: controller and plant partitioned for 1 s mid-run. The
// plant counts the missing commands, falls back to ua = 0 after
// fallback_after (0.1 s), says FALLBACK in its status, and follows the
// controller again once the partition heals; the recorder, behind a 20 %
// lossy link, counts its losses per topic.
TEST(HostsRealtime, PartitionFallsBackAndHandsBackRecorderCountsLosses) {
  TempDir dir("qcar_hosts_test_");
  Net n(dir, {"road", "controller", "plant", "recorder"});
  const auto rt = std::vector<std::string>{"--timing", "realtime"};
  const auto rec_log = dir / "recorder.log";
  qi::Process rec = n.spawn("recorder", "qcar-recorder",
                            n.common() + std::vector<std::string>{"--timing", "realtime", "--out", dir / "run.mcap", "--topics",
                                                                 "qcar/measurement,qcar/command,qcar/state,qcar/status"});
  ASSERT_TRUE(wait_ready(rec_log, rec)) << slurp(rec_log);
  // Started together, as qcar run does (the plant's clock starts with road sample 0).
  const double duration = 3.5;
  qi::Process plant = n.spawn("plant", "qcar-plant",
                              n.common() + std::vector<std::string>{"--timing", "realtime", "--duration", fmt::format("{}", duration),
                                                                    "--fallback-after", "0.1", "--out", dir / "sig.csv",
                                                                    "--summary", dir / "sum.json"});
  // The controller rides out the 1 s partition (the plant's lease expires
  // there after 250 ms): --dead-after 3, as a lab that expects such outages sets it.
  qi::Process ctl = n.spawn("controller", "qcar-controller",
                            n.common() + rt + std::vector<std::string>{"--law", "pa", "--id", "1", "--dead-after", "3"});
  // The recorder does not read qcar/road here: a real-time road starts
  // publishing once ONE reader has matched (road_node.cpp: wait_matched(1));
  // when that is the recorder's, its first window (reliable, volatile) is gone
  // before the plant matches, and the plant's progress, which keeps saying
  // period 0, stops the road from sending it again: seen here under load, the
  // plant waited for road sample 0 for 30 s (reported to the lead).
  std::this_thread::sleep_for(500ms);
  qi::Process road = n.spawn("road", "qcar-road", n.common() + rt + std::vector<std::string>{"--road", "step"});
  // The recorder's link lossy once discovery is done (a lost discovery
  // message waits for the builtin endpoints' 3 s heartbeat: that would be a
  // late match, not the data losses this counts).
  std::this_thread::sleep_for(700ms);
  auto lossy = n.net->link_loss("recorder", 0.20);
  std::this_thread::sleep_for(800ms);
  {
    auto cut = n.net->partition("controller", "plant");
    std::this_thread::sleep_for(1000ms);
  }
  ASSERT_EQ(wait_ok(plant, 30s, "qcar-plant"), 0) << slurp(dir / "plant.log");
  EXPECT_EQ(wait_ok(ctl, 30s, "qcar-controller"), 0) << slurp(dir / "controller.log");
  EXPECT_EQ(wait_ok(road, 30s, "qcar-road"), 0) << slurp(dir / "road.log");
  rec.signal(SIGTERM);  // its normal stop: 130 ("stopped by a signal", the file closed) or 0
  EXPECT_EQ(clean(wait_ok(rec, 30s, "qcar-recorder")), 0) << slurp(rec_log);

  const auto sum = nlohmann::json::parse(slurp(dir / "sum.json"));
  const auto d = qcar::recorder::read_measured_csv(dir / "sig.csv");
  const auto& fb = d.col("fallback");
  const auto& ctlid = d.col("controller");
  const auto& ua = d.col("ua");
  // The longest run of fallback periods: the partition's 1 s less fallback_after.
  std::size_t run = 0, longest = 0, end_of_longest = 0;
  for (std::size_t k = 0; k < fb.size(); ++k) {
    run = fb[k] != 0 ? run + 1 : 0;
    if (run > longest) {
      longest = run;
      end_of_longest = k;
    }
    if (fb[k] != 0) {
      ASSERT_EQ(ua[k], 0.0) << "fallback period " << k << " with ua != 0";
    }
  }
  EXPECT_GE(longest, 700u) << "no fallback of ~0.9 s during the 1 s partition";
  EXPECT_LE(longest, 1200u) << "fallback lasted beyond the partition";
  std::size_t before = 0, after = 0;
  const std::size_t start_of_longest = end_of_longest + 1 - longest;
  for (std::size_t k = 0; k < fb.size(); ++k)
    if (ctlid[k] == 1 && fb[k] == 0) {
      if (k < start_of_longest) ++before;
      if (k > end_of_longest) ++after;
    }
  EXPECT_GT(before, 300u) << "the controller did not drive the plant before the partition";
  EXPECT_GT(after, 300u) << "the plant did not hand back to the controller after the partition";
  EXPECT_GE(sum.value("missing_commands", 0), 700) << sum.dump();
  EXPECT_GE(sum.value("fallback_periods", 0), 700) << sum.dump();
  std::cout << fmt::format("[ figure ] real time across hosts, 1 s partition: late {}, missing {}, fallback {}\n",
                           sum.value("late_commands", 0), sum.value("missing_commands", 0),
                           sum.value("fallback_periods", 0));

  // The plant said so in its status (as recorded).
  std::string out;
  ASSERT_EQ(run_qcar({"record", "cat", dir / "run.mcap", "--topics", "qcar/status"}, dir / "cat.log", out, 60s), 0)
      << out;
  EXPECT_NE(out.find("FALLBACK"), std::string::npos) << "no FALLBACK status recorded:\n" << out.substr(0, 4000);

  // The recorder counted its losses per topic: about 20 % of qcar/measurement.
  namespace mc = qcar::recorder::mcap;
  const auto bytes = mc::load_file(dir / "run.mcap");
  const mc::IndexedReader reader(mc::ByteSpan(bytes.data(), bytes.size()), dir / "run.mcap");
  std::map<std::string, std::string> md;
  for (const auto& mi : reader.metadata_indexes())
    if (mi.name == "qcar.recorder") md = reader.read_metadata(mi).metadata;
  ASSERT_FALSE(md.empty()) << "no qcar.recorder metadata";
  for (const std::string topic : {"qcar/measurement", "qcar/command", "qcar/state"}) {
    ASSERT_TRUE(md.count(topic + ".seq_gaps")) << topic;
    const double msgs = std::stod(md.at(topic + ".messages"));
    // seq_gaps: what the recorder saw missing (dds_sample_lost counts the same
    // samples a second time: Fast DDS reports each gap as lost too).
    const double lost = std::stod(md.at(topic + ".seq_gaps"));
    std::cout << fmt::format("[ figure ] recorder behind 20 % loss: {} {} messages, {} counted lost ({:.1f} %)\n", topic,
                             msgs, lost, 100 * lost / (msgs + lost));
    // The link's 20 % from 0.7 s on (before that nothing is lost), plus what a
    // loaded machine drops by itself.
    EXPECT_GE(lost / (msgs + lost), 0.08) << topic;
    EXPECT_LE(lost / (msgs + lost), 0.35) << topic;
    if (topic != "qcar/command") {  // one per period: every period either recorded or counted lost
      EXPECT_NEAR(msgs + lost, sum.value("periods", 0.0), 3.0) << topic;
    }
  }
}

// ------------------------------------------------------------ qcar run --hosts netns

// The default scenario, every process on its own host: the summary, the
// processes seen inside their namespaces while it runs, the run equal to
// the in-process one.
TEST(HostsRun, DefaultScenarioEveryProcessOnItsOwnHost) {
  TempDir dir("qcar_hosts_test_");
  const auto why = qh::unavailable_reason();
  ASSERT_TRUE(why.empty()) << "test hosts cannot be made on this machine: " << why;
  std::map<std::string, bool> seen;
  std::string out;
  const int code = run_qcar({"run", "--hosts", "netns", "--out", dir / "out"}, dir / "run.log", out, 110s,
                            [&](qi::Process& p) {
                              const std::string prefix = fmt::format("qcar{}n0-", p.pid());
                              const auto end = std::chrono::steady_clock::now() + 60s;
                              while (p.running() && std::chrono::steady_clock::now() < end &&
                                     seen.size() < 3) {
                                for (const std::string h : {"road", "plant", "controller-1"}) {
                                  int c = 0;
                                  const auto pids = qh::run_command({"ip", "netns", "pids", prefix + h}, false, &c);
                                  if (c == 0 && !pids.empty()) seen[h] = true;
                                }
                                std::this_thread::sleep_for(50ms);
                              }
                            });
  ASSERT_EQ(code, 0) << out;
  for (const std::string h : {"road", "plant", "controller-1"}) EXPECT_TRUE(seen[h]) << "no process seen in host " << h;
  EXPECT_NE(out.find("hosts netns"), std::string::npos) << out;
  EXPECT_NE(out.find("body acceleration"), std::string::npos) << out;
  EXPECT_NE(out.find("lockstep over udp"), std::string::npos) << out;
  const auto j = nlohmann::json::parse(slurp(dir / "out/summary.json"));
  EXPECT_EQ(j.at("hosts").at("discovery"), "multicast");
  const double duration = j.at("scenario").at("duration_s").get<double>();
  compare_bitwise(reference(duration), qcar::recorder::read_measured_csv(dir / "out/signals.csv"), "qcar run");
}

namespace {
void discovery_run(TempDir& dir, const std::string& mode) {
  const auto why = qh::unavailable_reason();
  ASSERT_TRUE(why.empty()) << "test hosts cannot be made on this machine: " << why;
  const std::string sc = dir / "sc.toml";
  std::ofstream(sc) << "[run]\nhosts = \"netns\"\ndiscovery = \"" << mode << "\"\nduration = 1.0\ntimeout = 40\n";
  std::string out;
  const int code = run_qcar({"run", sc, "--out", dir / "out", "--json"}, dir / "run.log", out, 60s);
  ASSERT_EQ(code, 0) << out;
  const auto profiles = slurp(dir / "out/profiles.xml");
  const auto j = nlohmann::json::parse(out.substr(out.find("{\n")));
  EXPECT_EQ(j.at("hosts").at("discovery"), mode);
  if (mode == "peers") {
    EXPECT_NE(profiles.find("<initialPeersList>"), std::string::npos);
    for (const auto& [name, h] : j.at("hosts").at("hosts").items())
      EXPECT_NE(profiles.find("<address>" + h.at("ip").get<std::string>() + "</address>"), std::string::npos) << name;
  } else {
    EXPECT_NE(profiles.find("<discoveryProtocol>CLIENT</discoveryProtocol>"), std::string::npos);
    EXPECT_TRUE(j.at("hosts").at("hosts").contains("discovery"));
  }
  compare_bitwise(reference(1.0), qcar::recorder::read_measured_csv(dir / "out/signals.csv"), "qcar run " + mode);
}
}  // namespace

// Multicast dropped in every host; discovery by the initial-peers list.
TEST(HostsRun, DiscoveryByInitialPeersWithMulticastBlocked) {
  TempDir dir("qcar_hosts_test_");
  discovery_run(dir, "peers");
}

// Multicast dropped in every host; discovery by fast-discovery-server.
TEST(HostsRun, DiscoveryByServerWithMulticastBlocked) {
  TempDir dir("qcar_hosts_test_");
  discovery_run(dir, "server");
}

// The control for both: with multicast blocked and multicast discovery, the
// processes never find each other (the block is real for Fast DDS).
TEST(HostsRun, MulticastBlockedWithoutPeersOrServerFindsNobody) {
  TempDir dir("qcar_hosts_test_");
  Net n(dir, {"road", "controller", "plant"});
  auto block = n.net->block_multicast();
  qi::Process road = n.spawn("road", "qcar-road", n.common() + std::vector<std::string>{"--road", "step"});
  qi::Process ctl = n.spawn("controller", "qcar-controller", n.common() + std::vector<std::string>{"--law", "pa"});
  qi::Process plant = n.spawn("plant", "qcar-plant",
                              n.common() + std::vector<std::string>{"--duration", "0.2", "--out", dir / "sig.csv"});
  EXPECT_FALSE(plant.wait(5s).has_value()) << "the plant finished without discovery: " << slurp(dir / "plant.log");
  EXPECT_FALSE(fs::exists(dir / "sig.csv"));
}

// qcar run SIGKILLed mid-run: its janitor removes every host.
TEST(HostsRun, KilledQcarRunLeavesNoHosts) {
  TempDir dir("qcar_hosts_test_");
  const auto why = qh::unavailable_reason();
  ASSERT_TRUE(why.empty()) << "test hosts cannot be made on this machine: " << why;
  qi::Process p(bin("qcar"), {"run", "--hosts", "netns", "--out", dir / "out"}, dir / "run.log");
  const std::string prefix = fmt::format("qcar{}n0-", p.pid());
  auto has_hosts = [&] { return qh::run_command({"ip", "netns", "list"}, false).find(prefix) != std::string::npos; };
  const auto end = std::chrono::steady_clock::now() + 20s;
  while (!has_hosts() && p.running() && std::chrono::steady_clock::now() < end) std::this_thread::sleep_for(20ms);
  ASSERT_TRUE(has_hosts()) << slurp(dir / "run.log");
  std::this_thread::sleep_for(500ms);
  p.signal(SIGKILL);
  p.wait(5s);
  const auto gone = std::chrono::steady_clock::now() + 5s;
  while (has_hosts() && std::chrono::steady_clock::now() < gone) std::this_thread::sleep_for(20ms);
  EXPECT_FALSE(has_hosts()) << "hosts left behind by a killed qcar run";
}

// The per-run profile copy: only qcar.participant.udp's <builtin> changes;
// a file without that profile is refused, naming the file.
TEST(HostsDiscovery, ProfileCopyRewritesOnlyTheUdpParticipant) {
  const auto shipped = slurp(QCAR_PROFILES_FILE);
  qi::DiscoverySettings ds;
  ds.mode = qi::Discovery::Peers;
  ds.peers = {"10.231.0.1", "10.231.0.2"};
  const auto peers = qi::profiles_with_discovery(shipped, ds, "shipped");
  const auto udp = peers.find("profile_name=\"qcar.participant.udp\"");
  ASSERT_NE(udp, std::string::npos);
  const auto list = peers.find("<initialPeersList>");
  ASSERT_NE(list, std::string::npos);
  EXPECT_GT(list, udp);
  EXPECT_LT(list, peers.find("</participant>", udp)) << "the peers list is not in the udp participant";
  EXPECT_EQ(peers.find("<initialPeersList>", list + 1), std::string::npos) << "only one participant changed";
  EXPECT_NE(peers.find("<leaseDuration><sec>0</sec><nanosec>250000000</nanosec></leaseDuration>", udp),
            std::string::npos)
      << "the shipped lease is kept";
  // Everything before the udp participant is as shipped.
  EXPECT_EQ(peers.substr(0, udp), shipped.substr(0, udp));
  ds.mode = qi::Discovery::Multicast;
  EXPECT_EQ(qi::profiles_with_discovery(shipped, ds, "shipped"), shipped);
  ds.mode = qi::Discovery::Server;
  ds.server_ip = "10.231.0.9";
  const auto server = qi::profiles_with_discovery(shipped, ds, "shipped");
  EXPECT_NE(server.find("<address>10.231.0.9</address><port>11811</port>"), std::string::npos);
  try {
    qi::profiles_with_discovery("<dds><profiles/></dds>", ds, "broken.xml");
    FAIL() << "a file without the udp participant profile was accepted";
  } catch (const qi::DdsError& e) {
    EXPECT_NE(std::string(e.what()).find("broken.xml"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("qcar.participant.udp"), std::string::npos) << e.what();
  }
}
