// Real-time set-up through the node skeleton (--rt-priority, --cpus;
// docs/realtime.md), checked from outside the process as the kernel sees it:
// the scheduling policy of every thread (/proc/PID/task/TID/stat field 41),
// the affinity (Cpus_allowed_list) and the locked memory (VmLck) of a real
// qcar-road; and the refusals (bad CPU list, priority out of range, no
// privilege), each exit 2 naming what failed. Never a time.
#include <sched.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "qcar/idl/dds.h"
#include "qcar/idl/launch.h"
#include "qcar/test/support.h"

namespace qi = qcar::idl;
using qcar::test::bin;
using qcar::test::common;
using qcar::test::slurp;
using qcar::test::TempDir;
using qcar::test::operator+;

namespace {

/// Field `n` (1-based, as proc(5) numbers them) of /proc/.../stat.
long stat_field(const std::string& stat_path, int n) {
  const std::string s = slurp(stat_path);
  const auto close = s.rfind(')');  // the command name may hold spaces
  if (close == std::string::npos) return -1;
  std::istringstream in(s.substr(close + 2));
  std::string f;
  for (int i = 3; i <= n; ++i)
    if (!(in >> f)) return -1;
  return std::stol(f);
}

std::string status_value(pid_t pid, const std::string& key) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/status");
  for (std::string l; std::getline(f, l);)
    if (l.rfind(key + ":", 0) == 0) {
      auto v = l.substr(key.size() + 1);
      v.erase(0, v.find_first_not_of(" \t"));
      return v;
    }
  return {};
}

std::vector<std::string> tasks(pid_t pid) {
  std::vector<std::string> t;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/proc/" + std::to_string(pid) + "/task", ec))
    t.push_back(e.path().string());
  return t;
}

}  // namespace

// A qcar-road asked for SCHED_FIFO 10 on CPU 0: every one of its threads
// (the main thread and Fast DDS's, created after the set-up) runs SCHED_FIFO
// at priority 10 on CPU 0 only, and its memory is locked (VmLck > 0, where an
// unlocked process has 0).
TEST(Realtime, FifoAffinityAndLockedMemoryReachEveryThread) {
  if (geteuid() != 0) GTEST_FAIL() << "needs root (SCHED_FIFO, mlockall); CTest label realtime";
  TempDir dir("qcar_realtime_test_");
  const int domain = qi::private_domain(61);
  qi::Process road(bin("qcar-road"),
                   common(domain) + std::vector<std::string>{"--timing", "realtime", "--stay", "--rt-priority", "10",
                                                             "--cpus", "0"},
                   dir / "road.log");
  // Fast DDS's threads exist once the participant is up: wait until the
  // process has several threads (bounded), then look at each.
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (tasks(road.pid()).size() < 4 && road.running() && std::chrono::steady_clock::now() < end)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_TRUE(road.running()) << slurp(dir / "road.log");
  const auto all = tasks(road.pid());
  ASSERT_GE(all.size(), 4u) << "Fast DDS's threads never appeared";
  for (const auto& t : all) {
    EXPECT_EQ(stat_field(t + "/stat", 41), SCHED_FIFO) << t;
    EXPECT_EQ(stat_field(t + "/stat", 40), 10) << t;  // rt_priority
    std::ifstream st(t + "/status");
    std::string cpus;
    for (std::string l; std::getline(st, l);)
      if (l.rfind("Cpus_allowed_list:", 0) == 0) cpus = l.substr(l.find_first_not_of(" \t", 18));
    EXPECT_EQ(cpus, "0") << t;
  }
  const std::string lck = status_value(road.pid(), "VmLck");
  EXPECT_GT(std::stol(lck), 0) << "VmLck: " << lck;
  EXPECT_NE(slurp(dir / "road.log").find("real-time: SCHED_FIFO priority 10, memory locked, CPUs 0"), std::string::npos)
      << slurp(dir / "road.log");
  road.stop();
}

// Without the options nothing changes: the same process runs SCHED_OTHER
// with nothing locked (what the first test's assertions are measured against).
TEST(Realtime, WithoutTheOptionsTheDefaultPolicyAndNothingLocked) {
  TempDir dir("qcar_realtime_test_");
  const int domain = qi::private_domain(62);
  qi::Process road(bin("qcar-road"), common(domain) + std::vector<std::string>{"--timing", "realtime", "--stay"},
                   dir / "road.log");
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (tasks(road.pid()).size() < 4 && road.running() && std::chrono::steady_clock::now() < end)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_TRUE(road.running()) << slurp(dir / "road.log");
  for (const auto& t : tasks(road.pid())) EXPECT_EQ(stat_field(t + "/stat", 41), SCHED_OTHER) << t;
  EXPECT_EQ(status_value(road.pid(), "VmLck"), "0 kB");
  road.stop();
}

// Bad requests are refused before anything runs, exit 2, the message naming
// the option and the value.
TEST(Realtime, BadCpuListOrPriorityExitsTwoNamingIt) {
  TempDir dir("qcar_realtime_test_");
  const int domain = qi::private_domain(63);
  struct Case {
    std::vector<std::string> args;
    std::string expect;
  };
  const std::vector<Case> cases = {
      {{"--cpus", "0-x"}, "--cpus '0-x': 'x' is not a CPU number"},
      {{"--cpus", "999"}, "--cpus '999': CPU 999 is not available to this process"},
      {{"--cpus", "1-0"}, "--cpus '1-0': range '1-0' runs backwards"},
      {{"--rt-priority", "100"}, "--rt-priority"},
      {{"--rt-priority", "-1"}, "--rt-priority"},
  };
  int i = 0;
  for (const auto& c : cases) {
    const std::string log = dir / ("case" + std::to_string(i++) + ".log");
    qi::Process p(bin("qcar-road"), common(domain) + std::vector<std::string>{"--stay"} + c.args, log);
    EXPECT_EQ(qcar::test::wait_ok(p, std::chrono::seconds(20)), 2) << c.args.back();
    EXPECT_NE(slurp(log).find(c.expect), std::string::npos) << slurp(log);
  }
}

// A process without the privilege (here: root's child run as nobody, with
// every capability dropped) is refused SCHED_FIFO, says why and exits 2:
// it never runs silently at the default policy.
TEST(Realtime, WithoutPrivilegeRefusedNamingWhy) {
  if (geteuid() != 0) GTEST_FAIL() << "needs root to drop to nobody; CTest label realtime";
  if (!std::filesystem::exists("/usr/bin/setpriv")) GTEST_FAIL() << "setpriv (util-linux) not installed: build.sh installs it";
  TempDir dir("qcar_realtime_test_");
  std::filesystem::permissions(dir.path, std::filesystem::perms::all, std::filesystem::perm_options::add);
  const int domain = qi::private_domain(64);
  qi::Process p("/usr/bin/setpriv",
                std::vector<std::string>{"--reuid=65534", "--regid=65534", "--clear-groups", "--inh-caps=-all",
                                         "--bounding-set=-all", bin("qcar-road")} +
                    common(domain) + std::vector<std::string>{"--stay", "--rt-priority", "10"},
                dir / "road.log");
  EXPECT_EQ(qcar::test::wait_ok(p, std::chrono::seconds(20)), 2) << slurp(dir / "road.log");
  const std::string log = slurp(dir / "road.log");
  EXPECT_NE(log.find("--rt-priority 10: sched_setscheduler(SCHED_FIFO, 10) failed"), std::string::npos) << log;
  EXPECT_NE(log.find("not root and no CAP_SYS_NICE"), std::string::npos) << log;
  EXPECT_NE(log.find("RLIMIT_RTPRIO"), std::string::npos) << log;
}

// `qcar run --rt-priority 10` hands the set-up to the loop's processes (each
// log says what it got) and not to the recorder; the scenario's keys are
// checked, a bad one named.
TEST(Realtime, QcarRunPassesThePriorityAndChecksTheScenarioKeys) {
  TempDir dir("qcar_realtime_test_");
  {
    qcar::test::spit(dir / "bad_prio.toml", "[run]\nrt_priority = 100\n");
    qi::Process p(bin("qcar"), std::vector<std::string>{"run", dir / "bad_prio.toml"}, dir / "bad_prio.log");
    EXPECT_EQ(qcar::test::wait_ok(p, std::chrono::seconds(30)), 2);
    EXPECT_NE(slurp(dir / "bad_prio.log").find("key 'run.rt_priority'"), std::string::npos) << slurp(dir / "bad_prio.log");
  }
  {
    qcar::test::spit(dir / "bad_cpus.toml", "[plant]\ncpus = \"0-x\"\n");
    qi::Process p(bin("qcar"), std::vector<std::string>{"run", dir / "bad_cpus.toml"}, dir / "bad_cpus.log");
    EXPECT_EQ(qcar::test::wait_ok(p, std::chrono::seconds(30)), 2);
    EXPECT_NE(slurp(dir / "bad_cpus.log").find("key 'plant.cpus'"), std::string::npos) << slurp(dir / "bad_cpus.log");
  }
  if (geteuid() != 0) GTEST_FAIL() << "the run itself needs root (SCHED_FIFO); CTest label realtime";
  qcar::test::spit(dir / "rt.toml", "[run]\nduration = 0.5\n[road]\ncpus = \"0\"\n[[controller]]\nlaw = \"pa\"\ncpus = \"0\"\n");
  const std::string out = dir / "out";
  qi::Process run(bin("qcar"),
                  std::vector<std::string>{"run", dir / "rt.toml", "--out", out, "--profiles", QCAR_PROFILES_FILE,
                                           "--rt-priority", "10", "--record", out + "/run.mcap", "--quiet"},
                  dir / "run.log");
  ASSERT_EQ(qcar::test::wait_ok(run, std::chrono::seconds(90)), 0) << slurp(dir / "run.log");
  for (const char* role : {"plant", "road", "controller-1"})
    EXPECT_NE(slurp(out + "/" + role + ".log").find("real-time: SCHED_FIFO priority 10"), std::string::npos)
        << role << ": " << slurp(out + "/" + role + ".log");
  EXPECT_NE(slurp(out + "/road.log").find("CPUs 0"), std::string::npos);
  ASSERT_TRUE(std::filesystem::exists(out + "/recorder.log"));
  EXPECT_EQ(slurp(out + "/recorder.log").find("real-time:"), std::string::npos);
}

// `qcar latency --load N --rt-priority N --json FILE`: the workers and the
// policy are in the figures' config, the scheduling floor measured in the
// same run, deadline misses as a count and a ratio; statistics ordered.
// Small sample counts: the figures are there and consistent, not how fast
// this machine is.
TEST(Realtime, LatencyUnderLoadReportsTheSchedulingFloorAndMisses) {
  if (geteuid() != 0) GTEST_FAIL() << "needs root (SCHED_FIFO); CTest label realtime";
  TempDir dir("qcar_realtime_test_");
  const std::string out = dir / "latency.json";
  qi::Process p(bin("qcar"),
                std::vector<std::string>{"latency", "--rate", "500", "--samples", "300", "--load", "1", "--rt-priority",
                                         "10", "--profiles", QCAR_PROFILES_FILE, "--json", out},
                dir / "latency.log");
  ASSERT_EQ(qcar::test::wait_ok(p, std::chrono::seconds(120)), 0) << slurp(dir / "latency.log");
  const auto j = nlohmann::json::parse(slurp(out));
  EXPECT_EQ(j.at("config").at("load_workers").get<int>(), 1);
  EXPECT_EQ(j.at("config").at("rt_priority").get<int>(), 10);
  EXPECT_EQ(j.at("config").at("policy").get<std::string>(), "SCHED_FIFO");
  EXPECT_NE(slurp(dir / "latency.log").find("real-time: SCHED_FIFO priority 10"), std::string::npos);
  for (const auto* key : {"/loop/rtt_us", "/ping_pong/rtt_us", "/udp_floor/rtt_us", "/sched_floor/wakeup_us"}) {
    SCOPED_TRACE(key);
    const auto& r = j.at(nlohmann::json::json_pointer(key));
    EXPECT_GT(r.at("n").get<int>(), 0);
    EXPECT_LE(r.at("min").get<double>(), r.at("p50").get<double>());
    EXPECT_LE(r.at("p50").get<double>(), r.at("p99").get<double>());
    EXPECT_LE(r.at("p99").get<double>(), r.at("p999").get<double>());
    EXPECT_LE(r.at("p999").get<double>(), r.at("max").get<double>());
  }
  const auto periods = j.at("loop").at("periods").get<std::size_t>();
  EXPECT_GT(periods, 200u);
  EXPECT_LE(periods + j.at("loop").at("startup_unanswered").get<std::size_t>(), 300u);
  const double ratio = j.at("loop").at("deadline_miss_ratio").get<double>();
  EXPECT_DOUBLE_EQ(ratio, static_cast<double>(j.at("loop").at("deadline_misses").get<std::size_t>()) / periods);
  EXPECT_TRUE(j.at("sched_floor").contains("deadline_misses"));
  // Bad input: exit 2, naming the option.
  qi::Process bad(bin("qcar"), std::vector<std::string>{"latency", "--load", "65"}, dir / "bad.log");
  EXPECT_EQ(qcar::test::wait_ok(bad, std::chrono::seconds(30)), 2);
  EXPECT_NE(slurp(dir / "bad.log").find("--load"), std::string::npos) << slurp(dir / "bad.log");
}
