// qcar latency: the co-simulation loop's round trip against the transport
// and the platform, measured side by side in one run.
//
//  * loop: the real processes (qcar-road, qcar-controller, qcar-plant) with
//    the plant writing its per-period timestamps (--timing). Round trip =
//    measurement k written -> command k received by the plant (plant ->
//    controller -> plant); legs: road -> plant (sample k+1, published a
//    window ahead so off the critical path), plant -> controller,
//    controller (the law), controller -> plant. Timestamps: CLOCK_REALTIME
//    of Fast DDS source/reception timestamps, one host.
//  * ping_pong: a bare Fast DDS echo (qcar/bench/ping -> qcar/bench/pong) in
//    a forked child, the same transport, reliability and payload; the echo
//    answers in its listener (as the controller does), the pinger waits as
//    the plant does (--spin).
//  * udp_floor: a raw UDP socket echo on 127.0.0.1 in a forked child, the
//    same payload: what the platform costs with no middleware at all.
// In real time (--timing realtime | realtime_reliable) everything is paced at --rate and a
// period's answer is late ("deadline miss") when it takes longer than half a
// period (the plant's command budget). The UDP floor then runs during the
// loop and during the ping-pong, so a miss of either can be matched with a
// floor miss within two periods (a stall of the machine that no middleware
// could avoid).
// In lockstep (--timing lockstep) each exchange starts when the previous one ends.
//  * sched_floor: a timer thread in this process at the loop's policy (a
//    cyclictest-like clock_nanosleep(TIMER_ABSTIME) every millisecond) for the
//    whole measurement: how late the machine wakes a thread up, the least any
//    period can cost.
// --load N starts N CPU-bound workers (forked, spinning at the default
// policy) beside the measurement; --rt-priority N makes the loop's processes,
// the ping-pong's two ends, the UDP echo and the timer thread SCHED_FIFO at N
// with their memory locked (qcar/cli/realtime.h), the workers staying at the
// default policy.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <time.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "qcar/idl/dds.h"
#include "qcar/idl/launch.h"
#include "qcar/idl/node.h"
#include "qcar/cli/cli.h"
#include "qcar/cli/realtime.h"
#include "qcar/app/commands.h"
#include "qcar/app/commands.h"
#include "qcar/security/secure.h"
#include "qcar/app/run_hosts.h"

namespace qcar::app {

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct LatencyOptions {
  std::string transport = "shm";
  std::string hosts = "none";  ///< --hosts none|netns
  std::string timing = "realtime";  ///< --timing lockstep|realtime|realtime_reliable, as every qcar executable
  double rate = 1000;                ///< --rate [Hz]: the pace in real time, the control rate in lockstep
  bool realtime() const { return timing != "lockstep"; }
  bool reliable() const { return timing != "realtime"; }
  /// [Hz] the exchanges' pace: 0 = back to back (lockstep).
  double pace() const { return realtime() ? rate : 0.0; }
  const char* reliability() const { return reliable() ? "reliable" : "best-effort"; }
  int samples = 5000;
  int payload = 104;  // bytes: the Measurement's CDR body (13 x 8)
  std::string raw;
  idl::JsonOutput json;  ///< --json [FILE]
  std::string profiles;
  int domain = -1;
  double budget = 0.5;  // part of a period an answer may take
  double spin = -1;  // [s] the plant's (and the pinger's) poll before blocking (qcar-plant --spin); < 0: its default
  std::string secure;  // --secure DIR: the loop's processes with identities road, controller-1, plant
  int load = 0;         // --load N: CPU-bound workers beside the measurement
  int rt_priority = 0;  // --rt-priority N: SCHED_FIFO for everything measured; 0: off
};

struct Stats {
  double min = 0, p50 = 0, p90 = 0, p99 = 0, p999 = 0, max = 0;
  std::size_t n = 0;
};

Stats stats_us(std::vector<double> ns) {
  Stats s;
  ns.erase(std::remove_if(ns.begin(), ns.end(), [](double v) { return !(v > 0); }), ns.end());
  s.n = ns.size();
  if (ns.empty()) return s;
  std::sort(ns.begin(), ns.end());
  auto q = [&](double p) {
    const double pos = p * static_cast<double>(ns.size() - 1);
    const auto i = static_cast<std::size_t>(pos);
    const double f = pos - static_cast<double>(i);
    return (i + 1 < ns.size() ? ns[i] * (1 - f) + ns[i + 1] * f : ns[i]) / 1000.0;
  };
  s.min = ns.front() / 1000.0;
  s.p50 = q(0.5);
  s.p90 = q(0.9);
  s.p99 = q(0.99);
  s.p999 = q(0.999);
  s.max = ns.back() / 1000.0;
  return s;
}

nlohmann::json to_json(const Stats& s) {
  return {{"min", s.min}, {"p50", s.p50}, {"p90", s.p90}, {"p99", s.p99}, {"p999", s.p999}, {"max", s.max},
          {"n", s.n}};
}

// ---------------------------------------------------------------- UDP floor

struct UdpEcho {
  pid_t pid = -1;
  sockaddr_in addr{};
};

/// Forks a child echoing every datagram on 127.0.0.1:<ephemeral> (before any DDS thread exists).
UdpEcho start_udp_echo() {
  const int s = socket(AF_INET, SOCK_DGRAM, 0);
  if (s < 0) throw std::runtime_error(fmt::format("qcar latency: socket(): {}", std::strerror(errno)));
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  if (bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0)
    throw std::runtime_error(fmt::format("qcar latency: bind(127.0.0.1): {}", std::strerror(errno)));
  socklen_t len = sizeof a;
  getsockname(s, reinterpret_cast<sockaddr*>(&a), &len);
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error(fmt::format("qcar latency: fork(): {}", std::strerror(errno)));
  if (pid == 0) {
    signal(SIGTERM, SIG_DFL);
    signal(SIGINT, SIG_DFL);
    std::vector<char> buf(70000);
    for (;;) {
      sockaddr_in from{};
      socklen_t fl = sizeof from;
      const auto n = recvfrom(s, buf.data(), buf.size(), 0, reinterpret_cast<sockaddr*>(&from), &fl);
      if (n > 0) sendto(s, buf.data(), static_cast<std::size_t>(n), 0, reinterpret_cast<sockaddr*>(&from), fl);
      if (getppid() == 1) _exit(0);
    }
  }
  close(s);
  return {pid, a};
}

struct FloorSample {
  std::int64_t t_ns = 0;  // send time (CLOCK_REALTIME)
  double rtt_ns = 0;      // 0 = lost
};

/// Pings the echo `n` times (or until *stop) at `rate` (0: back to back).
std::vector<FloorSample> udp_ping(const UdpEcho& echo, int n, double rate, int payload, double timeout_s,
                                  const std::atomic<bool>* stop = nullptr) {
  const int s = socket(AF_INET, SOCK_DGRAM, 0);
  if (s < 0) throw std::runtime_error(fmt::format("qcar latency: socket(): {}", std::strerror(errno)));
  std::vector<char> out(static_cast<std::size_t>(std::max(payload, 16))), in(out.size() + 64);
  std::vector<FloorSample> r;
  r.reserve(static_cast<std::size_t>(n));
  const auto t0 = Clock::now() + std::chrono::milliseconds(5);
  for (int k = 0; stop ? !stop->load() : k < n; ++k) {
    if (rate > 0) std::this_thread::sleep_until(t0 + std::chrono::duration_cast<Clock::duration>(
                                                         std::chrono::duration<double>(k / rate)));
    std::uint64_t seq = static_cast<std::uint64_t>(k);
    std::memcpy(out.data(), &seq, sizeof seq);
    const auto send = Clock::now();
    FloorSample fs{idl::realtime_ns(), 0};
    sendto(s, out.data(), out.size(), 0, reinterpret_cast<const sockaddr*>(&echo.addr), sizeof echo.addr);
    for (;;) {
      const auto left = timeout_s - std::chrono::duration<double>(Clock::now() - send).count();
      if (left <= 0) break;
      pollfd p{s, POLLIN, 0};
      if (poll(&p, 1, std::max(1, static_cast<int>(left * 1000))) <= 0) break;
      const auto m = recv(s, in.data(), in.size(), 0);
      std::uint64_t got = 0;
      if (m >= 8) std::memcpy(&got, in.data(), sizeof got);
      if (got == seq) {
        fs.rtt_ns = static_cast<double>(std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - send).count());
        break;
      }
    }
    r.push_back(fs);
  }
  close(s);
  return r;
}

/// Runs `work` with the UDP floor pinging the echo at `rate` beside it (in a
/// thread of its own), so that a stall of the machine during `work` shows in
/// `floor` too. The floor stops, and its thread is joined, however `work` ends.
template <class F>
void with_floor_beside(const UdpEcho& echo, double rate, int payload, double timeout_s,
                       std::vector<FloorSample>& floor, F&& work) {
  std::atomic<bool> stop{false};
  std::thread t([&] { floor = udp_ping(echo, 0, rate, payload, timeout_s, &stop); });
  try {
    work();
  } catch (...) {
    stop = true;
    t.join();
    throw;
  }
  stop = true;
  t.join();
}

// ------------------------------------------------------------ load

/// N forked children spinning at the default policy until killed (or
/// orphaned): a loaded lab PC, the same each run.
struct Load {
  std::vector<pid_t> pids;
  explicit Load(int n) {
    for (int i = 0; i < n; ++i) {
      const pid_t pid = fork();
      if (pid < 0) {
        stop();
        throw std::runtime_error(fmt::format("qcar latency: --load: fork(): {}", std::strerror(errno)));
      }
      if (pid == 0) {
        signal(SIGTERM, SIG_DFL);
        signal(SIGINT, SIG_DFL);
        volatile std::uint64_t x = 0;
        for (;;) {
          for (int k = 0; k < 1000000; ++k) x = x + 1;
          if (getppid() == 1) _exit(0);
        }
      }
      pids.push_back(pid);
    }
  }
  void stop() {
    for (const pid_t p : pids) kill(p, SIGKILL);
    for (const pid_t p : pids) waitpid(p, nullptr, 0);
    pids.clear();
  }
  ~Load() { stop(); }
  Load(const Load&) = delete;
  Load& operator=(const Load&) = delete;
};

// ---------------------------------------------------- scheduling floor

/// A cyclictest-like timer thread: wakes up every `interval` (absolute
/// CLOCK_MONOTONIC deadlines) until stopped and records how late each
/// wake-up was. It runs at the policy of the thread that starts it.
class SchedFloor {
 public:
  struct Wakeup {
    std::int64_t t_ns;  ///< when it woke up (CLOCK_REALTIME, as the loop's and the ping-pong's timestamps)
    double late_ns;
  };
  explicit SchedFloor(std::chrono::nanoseconds interval) : interval_(interval.count()) {
    late_ns_.reserve(1 << 20);
    t_ = std::thread([this] { run(); });
  }
  ~SchedFloor() { stop(); }
  SchedFloor(const SchedFloor&) = delete;
  SchedFloor& operator=(const SchedFloor&) = delete;
  /// Stops the thread; the wake-ups.
  const std::vector<Wakeup>& stop() {
    if (t_.joinable()) {
      stop_ = true;
      t_.join();
    }
    return late_ns_;
  }

 private:
  void run() {
    cli::prefault_stack(64 * 1024);
    timespec next{};
    clock_gettime(CLOCK_MONOTONIC, &next);
    auto add = [&](timespec& t) {
      t.tv_nsec += interval_;
      while (t.tv_nsec >= 1000000000L) {
        t.tv_nsec -= 1000000000L;
        ++t.tv_sec;
      }
    };
    add(next);
    while (!stop_.load(std::memory_order_relaxed) && late_ns_.size() < late_ns_.capacity()) {
      while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr) == EINTR) {
      }
      timespec now{};
      clock_gettime(CLOCK_MONOTONIC, &now);
      const double late = static_cast<double>(now.tv_sec - next.tv_sec) * 1e9 + static_cast<double>(now.tv_nsec - next.tv_nsec);
      // A wake-up exactly on time is a sample too (stats_us drops values <= 0).
      late_ns_.push_back({idl::realtime_ns(), std::max(late, 1.0)});
      add(next);
    }
  }
  long interval_;
  std::vector<Wakeup> late_ns_;
  std::atomic<bool> stop_{false};
  std::thread t_;
};

// ------------------------------------------------------- DDS ping-pong

/// Forks the echo child; it creates its own participant (after the fork).
pid_t start_dds_echo(int domain, idl::Transport tr, const std::string& set, const std::string& profiles,
                     const RunHosts* hosts = nullptr, int rt_priority = 0) {
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error(fmt::format("qcar latency: fork(): {}", std::strerror(errno)));
  if (pid != 0) return pid;
  int code = 0;
  try {
    if (hosts) hosts->network().enter("echo");  // --hosts netns: the echo on a host of its own
    (void)cli::apply_realtime({rt_priority, ""});  // as the controller it stands for (mlockall is not inherited)
    idl::g_stop = false;
    idl::install_stop_handlers();
    idl::load_profiles(profiles);
    idl::Participant p(domain, tr, "qcar-latency-echo");
    auto r = p.reader<msg::Ping, msg::PingPubSubType>(idl::topic::ping, idl::endpoint_profile(set, "ping", false, tr));
    auto w = p.writer<msg::Ping, msg::PingPubSubType>(idl::topic::pong, idl::endpoint_profile(set, "ping", true, tr));
    // The echo answers in Fast DDS's receive thread, from on_data_available,
    // as Fast DDS's LatencyTest does (and as qcar-controller does): no
    // hand-over to another thread. The pong writer is keep-last, so write()
    // never waits inside the callback.
    struct Echo : eprosima::fastdds::dds::DataReaderListener {
      idl::Reader<msg::Ping>* r = nullptr;
      idl::Writer<msg::Ping>* w = nullptr;
      msg::Ping ping;
      std::mutex mu;
      std::atomic<bool> failed{false};
      void on_data_available(eprosima::fastdds::dds::DataReader*) override {
        std::lock_guard<std::mutex> lock(mu);
        try {
          while (r->take(ping)) w->write(ping);
        } catch (const std::exception& e) {
          std::fprintf(stderr, "qcar latency: echo: %s\n", e.what());
          failed = true;
        }
      }
    } echo;
    echo.r = &r;
    echo.w = &w;
    r.listen(&echo);
    while (!idl::g_stop && getppid() != 1 && !echo.failed) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    r.listen(nullptr);
    { std::lock_guard<std::mutex> lock(echo.mu); }
    if (echo.failed) code = 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "qcar latency: echo: %s\n", e.what());
    code = 1;
  }
  _exit(code);
}

std::vector<FloorSample> dds_ping(idl::Participant& p, idl::Transport tr, const std::string& set, int n, double rate,
                                  int payload, double timeout_s, double spin_s) {
  msg::Ping ping, pong;
  ping.payload().assign(static_cast<std::size_t>(payload), 0x5a);
  // Endpoints matched and an echo answered (warm-up). Matched endpoints
  // whose echo never answers within 2 s (seen with reliable endpoints, about
  // 1 run in 5, cause not found: the echo's side of the match) get new
  // endpoints, up to three times; the count is reported.
  idl::Writer<msg::Ping> w;
  idl::Reader<msg::Ping> r;
  bool answered = false;
  for (int attempt = 0; attempt < 3 && !answered && !idl::g_stop; ++attempt) {
    if (attempt > 0) std::fprintf(stderr, "qcar latency: the ping-pong echo did not answer; new endpoints (%d)\n", attempt);
    w = p.writer<msg::Ping, msg::PingPubSubType>(idl::topic::ping, idl::endpoint_profile(set, "ping", true, tr));
    r = p.reader<msg::Ping, msg::PingPubSubType>(idl::topic::pong, idl::endpoint_profile(set, "ping", false, tr));
    if (!w.wait_matched(1, std::chrono::seconds(20)) || !r.wait_matched(1, std::chrono::seconds(20)))
      throw std::runtime_error("qcar latency: the ping-pong echo did not match within 20 s");
    for (int i = 0; i < 100 && !answered; ++i) {
      ping.seq(~0ULL);
      w.write(ping);
      answered = r.wait(std::chrono::milliseconds(20)) && r.take(pong);
    }
  }
  while (r.take(pong)) {
  }
  std::vector<FloorSample> out;
  out.reserve(static_cast<std::size_t>(n));
  const auto t0 = Clock::now();
  for (int k = 0; k < n && !idl::g_stop; ++k) {
    if (rate > 0) std::this_thread::sleep_until(t0 + std::chrono::duration_cast<Clock::duration>(
                                                         std::chrono::duration<double>(k / rate)));
    ping.seq(static_cast<std::uint64_t>(k));
    const auto send = Clock::now();
    FloorSample s{idl::realtime_ns(), 0};
    w.write(ping);
    // The pong is awaited as the plant awaits its command (--spin, then
    // block), so that both round trips end the same way.
    std::int64_t rx_ns = 0;
    auto take_k = [&] {
      bool done = false;
      eprosima::fastdds::dds::SampleInfo info;
      while (r.take(pong, &info))
        if (pong.seq() == static_cast<std::uint64_t>(k)) {
          done = true;
          rx_ns = idl::reception_ns(info);
        }
      return done;
    };
    const auto spin_us = std::chrono::microseconds(std::llround(std::min(spin_s, timeout_s) * 1e6));
    bool done = idl::spin_take(take_k, spin_us);
    while (!done) {
      const double left = timeout_s - std::chrono::duration<double>(Clock::now() - send).count();
      if (left <= 0) break;
      r.wait(std::chrono::microseconds(static_cast<long>(left * 1e6) + 1));
      done = take_k();
    }
    // Written -> received by Fast DDS (the pong's reception timestamp), as the
    // loop's round trip is measured (measurement written -> command received).
    if (done) s.rtt_ns = static_cast<double>(rx_ns - s.t_ns);
    out.push_back(s);
  }
  return out;
}

// ---------------------------------------------------------------- loop

struct LoopTiming {
  std::vector<std::int64_t> meas_tx;
  std::vector<double> rtt, road_plant, plant_controller, controller, controller_plant;
};

LoopTiming read_timing(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error("qcar latency: the plant wrote no timing file " + path);
  LoopTiming t;
  std::string line;
  std::getline(f, line);  // header
  while (std::getline(f, line)) {
    std::istringstream ss(line);
    std::int64_t v[7];
    char comma;
    ss >> v[0];
    for (int i = 1; i < 7; ++i) ss >> comma >> v[i];
    const auto [k, road_tx, road_rx, meas_tx, meas_rx, cmd_tx, cmd_rx] = std::tuple{v[0], v[1], v[2], v[3], v[4], v[5], v[6]};
    (void)k;
    t.meas_tx.push_back(meas_tx);
    auto d = [](std::int64_t a, std::int64_t b) { return a > 0 && b > 0 ? static_cast<double>(b - a) : 0.0; };
    t.rtt.push_back(d(meas_tx, cmd_rx));
    t.road_plant.push_back(d(road_tx, road_rx));
    t.plant_controller.push_back(d(meas_tx, meas_rx));
    t.controller.push_back(d(meas_rx, cmd_tx));
    t.controller_plant.push_back(d(cmd_tx, cmd_rx));
  }
  return t;
}

/// The plant's poll before it blocks for its command (qcar-plant --spin and
/// its default), which the ping-pong's pinger uses too.
double spin_of(const LatencyOptions& o) { return std::max(0.0, o.spin); }

LoopTiming run_loop(const LatencyOptions& o, int domain, const std::string& profiles, const fs::path& dir,
                    double control_rate, const RunHosts* hosts = nullptr) {
  const std::string& qos = o.timing;
  const double rate = o.realtime() ? o.rate : control_rate;
  std::vector<std::string> common = {"--domain", std::to_string(domain), "--profiles", profiles,
                                     "--transport", o.transport, "--rate", fmt::format("{}", rate)};
  if (o.rt_priority > 0) common.insert(common.end(), {"--rt-priority", std::to_string(o.rt_priority)});
  auto with = [&](std::vector<std::string> extra, const std::string& identity = {}) {
    auto a = common;
    security::secure_child(o.secure, identity, a);  // no-op unless --secure
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  const std::string timing = (dir / "timing.csv").string();
  auto spawn = [&](const std::string& role, const std::vector<std::string>& args) {
    const auto bin = idl::find_binary("qcar-" + role), log = (dir / (role + ".log")).string();
    return hosts ? hosts->spawn(role, bin, args, log) : idl::Process(bin, args, log);
  };
  idl::Process road = spawn("road", with({"--timing", qos}, "road"));
  idl::Process ctl = spawn("controller", with({"--timing", qos}, "controller-1"));
  // Let discovery settle so the first periods measure the loop, not the matching.
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  auto plant_args = with({"--duration", fmt::format("{}", o.samples / rate), "--timing-csv", timing, "--timing", qos}, "plant");
  idl::Process plant = spawn("plant", plant_args);
  const double limit = 60.0 + 5.0 * o.samples / rate;
  std::optional<int> code;
  const auto end = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(limit));
  while (!(code = plant.wait(std::chrono::milliseconds(50)))) {
    if (idl::g_stop || Clock::now() > end) break;
  }
  if (!code || *code != 0) {
    plant.stop();
    throw std::runtime_error(fmt::format("qcar latency: qcar-plant {} (log: {})",
                                         code ? fmt::format("exited with code {}", *code) : "did not finish",
                                         (dir / "plant.log").string()));
  }
  ctl.wait(std::chrono::seconds(3));
  road.wait(std::chrono::seconds(3));
  auto t = read_timing(timing);
  // The first and the last period are not round trips of a running loop.
  return t;
}

void run_latency(const LatencyOptions& o) {
  idl::Transport tr;
  try {
    tr = idl::transport_from_string(o.transport);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  if (o.samples < 10) throw UsageError("--samples must be >= 10");
  if (o.payload < 16 || o.payload > 65536) throw UsageError("--payload must be in [16, 65536] bytes");
  const bool realtime = o.realtime();
  const double period = realtime ? 1.0 / o.rate : 0.0;
  const double budget_ns = realtime ? o.budget * period * 1e9 : 0.0;
  const std::string bench_set = o.reliable() ? "bench_reliable" : "bench_best_effort";
  std::string profiles = idl::find_profiles_file(o.profiles);
  const int domain = o.domain >= 0 ? o.domain : idl::private_domain(7);
  // The loop's own domain: the next one when --domain is given, else another reserved one.
  const int loop_domain = o.domain >= 0 ? (domain + 1 > 232 ? 1 : domain + 1) : idl::private_domain(8);
  const double timeout_s = realtime ? period : 1.0;
  const double spin = spin_of(o);

  fs::path dir = fs::temp_directory_path() / fmt::format("qcar-latency-{}", getpid());
  fs::create_directories(dir);

  // --hosts netns (over UDP): the pinger (this process, from here on), the
  // echo, road, controller and plant each on a host of its own; the UDP floor
  // stays on the pinger's loopback (the platform without any link).
  std::unique_ptr<RunHosts> hosts;
  if (o.hosts == "netns") {
    if (tr != idl::Transport::Udp) throw UsageError("--hosts netns needs --transport udp (hosts share no memory)");
    hosts = std::make_unique<RunHosts>(std::vector<std::string>{"pinger", "echo", "road", "controller", "plant"},
                                       idl::Discovery::Multicast, profiles, dir.string());
    profiles = hosts->profiles();
    hosts->network().enter("pinger");
    fmt::print(stderr, "qcar latency: {}\n", hosts->describe());
  }
  if (o.load < 0 || o.load > 64) throw UsageError("--load must be in [0, 64] workers");
  // The load first, at the default policy; then this process's real-time
  // set-up, which the echoes forked next, the ping-pong's and the timer's
  // threads and the loop's processes (with --rt-priority of their own) inherit.
  Load load(o.load);
  const std::string rt_line = cli::apply_realtime({o.rt_priority, ""});
  if (!rt_line.empty()) fmt::print(stderr, "qcar latency: {}\n", rt_line);
  // Children forked before this process starts any DDS thread.
  const UdpEcho echo = start_udp_echo();
  const pid_t dds_echo = start_dds_echo(domain, tr, bench_set, profiles, hosts.get(), o.rt_priority);
  auto reap = [&] {
    kill(echo.pid, SIGTERM);
    kill(dds_echo, SIGTERM);
    waitpid(echo.pid, nullptr, 0);
    waitpid(dds_echo, nullptr, 0);
  };
  idl::g_stop = false;
  idl::install_stop_handlers();

  std::vector<FloorSample> floor, pingpong, pp_floor;  // pp_floor: the floor during the ping-pong (real time)
  LoopTiming loop;
  std::vector<SchedFloor::Wakeup> all_wakeups;  // the scheduling floor's, from the ping-pong's start to the loop's end
  try {
    SchedFloor sched_floor(std::chrono::milliseconds(1));
    if (!realtime) floor = udp_ping(echo, o.samples, 0, o.payload, timeout_s);
    {
      idl::load_profiles(profiles);
      idl::Participant p(domain, tr, "qcar-latency");
      // In real time the floor also runs beside the ping-pong, so that the
      // bare middleware's misses can be told from the machine's stalls too.
      auto ping_pong = [&] { pingpong = dds_ping(p, tr, bench_set, o.samples, o.pace(), o.payload, timeout_s, spin); };
      if (realtime)
        with_floor_beside(echo, o.rate, o.payload, timeout_s, pp_floor, ping_pong);
      else
        ping_pong();
    }
    kill(dds_echo, SIGTERM);
    if (realtime) {  // the floor runs during the loop, to tell the machine's stalls from the loop's
      with_floor_beside(echo, o.rate, o.payload, timeout_s, floor,
                        [&] { loop = run_loop(o, loop_domain, profiles, dir, o.rate, hosts.get()); });
    } else {
      loop = run_loop(o, loop_domain, profiles, dir, o.rate, hosts.get());
    }
    all_wakeups = sched_floor.stop();
  } catch (...) {
    reap();
    throw;
  }
  reap();
  load.stop();

  // Drop the first period (discovery) and the last (no command needed).
  auto trim = [](std::vector<double> v) {
    if (v.size() > 2) v = std::vector<double>(v.begin() + 1, v.end() - 1);
    return v;
  };
  const auto loop_rtt = stats_us(trim(loop.rtt));
  auto rtts = [](const std::vector<FloorSample>& v) {
    std::vector<double> r;
    for (const auto& s : v) r.push_back(s.rtt_ns);
    return r;
  };
  const auto pp = stats_us(rtts(pingpong));
  const auto fl = stats_us(rtts(floor));
  // Lockstep: what one step of the loop costs (measurement k written ->
  // measurement k+1 written: the round trip, the law and the plant's own
  // work), the "a step costs at most 1.5x the ping-pong's round trip".
  std::vector<double> steps;
  for (std::size_t k = 1; k + 2 < loop.meas_tx.size(); ++k)
    if (loop.meas_tx[k] > 0 && loop.meas_tx[k + 1] > 0)
      steps.push_back(static_cast<double>(loop.meas_tx[k + 1] - loop.meas_tx[k]));
  const auto step = stats_us(steps);
  // The scheduling floor while something was measured: during the ping-pong
  // and the loop's periods, not while the loop's processes start (each locks
  // and faults in its memory at the same priority).
  std::vector<double> wakeups;
  {
    auto window = [](std::int64_t a, std::int64_t b) { return std::pair{a, b}; };
    std::vector<std::pair<std::int64_t, std::int64_t>> windows;
    if (!pingpong.empty()) windows.push_back(window(pingpong.front().t_ns, pingpong.back().t_ns));
    if (loop.meas_tx.size() > 2) windows.push_back(window(loop.meas_tx[1], loop.meas_tx[loop.meas_tx.size() - 2]));
    for (const auto& w : all_wakeups)
      for (const auto& [a, b] : windows)
        if (w.t_ns >= a && w.t_ns <= b) {
          wakeups.push_back(w.late_ns);
          break;
        }
  }
  const auto wake = stats_us(wakeups);
  // A figure from no samples is no figure: say what got none, exit 1.
  {
    std::vector<std::string> none;
    if (loop_rtt.n == 0) none.push_back(fmt::format("the loop's round trip ({} periods, none answered)", loop.rtt.size()));
    if (pp.n == 0) none.push_back(fmt::format("the DDS ping-pong ({} pings, no pong)", pingpong.size()));
    if (fl.n == 0) none.push_back(fmt::format("the UDP floor ({} datagrams, no echo)", floor.size()));
    if (wake.n == 0) none.push_back("the scheduling floor (no timer wake-up)");
    if (!none.empty()) {
      std::string list;
      for (const auto& w : none) list += (list.empty() ? "" : "; ") + w;
      fs::remove_all(dir);
      throw std::runtime_error("qcar latency: no samples from " + list);
    }
  }
  double steps_per_s = 0;
  if (loop.meas_tx.size() > 3 && loop.meas_tx[loop.meas_tx.size() - 2] > loop.meas_tx[1])
    steps_per_s = static_cast<double>(loop.meas_tx.size() - 3) * 1e9 /
                  static_cast<double>(loop.meas_tx[loop.meas_tx.size() - 2] - loop.meas_tx[1]);

  nlohmann::json j;
  j["config"] = {{"transport", o.transport}, {"hosts", o.hosts}, {"timing", o.timing},
                 {"reliability", o.reliability()}, {"rate_hz", o.rate}, {"spin_s", spin},
                 {"samples", o.samples}, {"payload_bytes", o.payload}, {"load_workers", o.load},
                 {"rt_priority", o.rt_priority}, {"policy", o.rt_priority > 0 ? "SCHED_FIFO" : "SCHED_OTHER"},
                 {"loop_payload_bytes", "Measurement 112 / ActuatorCommand 56 (fixed types)"}};
  j["loop"]["rtt_us"] = to_json(loop_rtt);
  j["loop"]["legs_us"] = {{"road_to_plant", to_json(stats_us(trim(loop.road_plant)))},
                          {"plant_to_controller", to_json(stats_us(trim(loop.plant_controller)))},
                          {"controller_law", to_json(stats_us(trim(loop.controller)))},
                          {"controller_to_plant", to_json(stats_us(trim(loop.controller_plant)))}};
  if (!realtime) {
    j["loop"]["step_us"] = to_json(step);
    j["loop"]["steps_per_s"] = steps_per_s;
  }
  j["ping_pong"]["rtt_us"] = to_json(pp);
  j["udp_floor"]["rtt_us"] = to_json(fl);
  j["sched_floor"]["wakeup_us"] = to_json(wake);
  j["sched_floor"]["interval_us"] = 1000;
  j["ratios"] = {{"loop_over_ping_pong_p50", pp.p50 > 0 ? loop_rtt.p50 / pp.p50 : 0.0},
                 {"loop_over_ping_pong_p99", pp.p99 > 0 ? loop_rtt.p99 / pp.p99 : 0.0},
                 {"loop_over_floor_p50", fl.p50 > 0 ? loop_rtt.p50 / fl.p50 : 0.0},
                 {"loop_over_floor_p99", fl.p99 > 0 ? loop_rtt.p99 / fl.p99 : 0.0}};
  if (!realtime) {
    j["ratios"]["step_over_ping_pong_p50"] = pp.p50 > 0 ? step.p50 / pp.p50 : 0.0;
    j["ratios"]["step_over_ping_pong_p99"] = pp.p99 > 0 ? step.p99 / pp.p99 : 0.0;
  }
  if (realtime) {
    // A period misses its deadline when its answer is not back within the
    // budget; a miss is the machine's when the floor running beside it missed
    // within two periods of it.
    const auto per_ns = static_cast<std::int64_t>(period * 1e9);
    auto miss_times = [&](const std::vector<FloorSample>& v) {
      std::vector<std::int64_t> t;
      for (const auto& s : v)
        if (!(s.rtt_ns > 0) || s.rtt_ns > budget_ns) t.push_back(s.t_ns);
      return t;
    };
    auto seen_by = [&](const std::vector<std::int64_t>& floor_t, std::int64_t t) {
      const auto it = std::lower_bound(floor_t.begin(), floor_t.end(), t - 2 * per_ns);
      return it != floor_t.end() && *it <= t + 2 * per_ns;
    };
    const auto floor_miss_t = miss_times(floor);
    // The plant starts its periods at once; until the controller has matched
    // its measurement writer (tens of periods here) nothing can answer. Those
    // start-up periods are counted apart, the misses from the first answer on.
    std::size_t first = 1;
    while (first + 1 < loop.rtt.size() && !(loop.rtt[first] > 0)) ++first;
    std::size_t misses = 0, explained = 0;
    for (std::size_t k = first; k + 1 < loop.rtt.size(); ++k) {
      if (loop.rtt[k] > 0 && loop.rtt[k] <= budget_ns) continue;
      ++misses;
      if (seen_by(floor_miss_t, loop.meas_tx[k])) ++explained;
    }
    const auto pp_floor_t = miss_times(pp_floor);
    std::size_t pp_misses = 0, pp_explained = 0;
    for (const auto& s : pingpong)
      if (!(s.rtt_ns > 0) || s.rtt_ns > budget_ns) {
        ++pp_misses;
        if (seen_by(pp_floor_t, s.t_ns)) ++pp_explained;
      }
    j["ping_pong"]["deadline_misses_not_in_floor"] = pp_misses - pp_explained;
    j["ping_pong"]["floor_misses"] = pp_floor_t.size();
    j["loop"]["deadline_misses"] = misses;
    j["loop"]["deadline_misses_not_in_floor"] = misses - explained;
    j["loop"]["floor_misses"] = floor_miss_t.size();
    j["ping_pong"]["deadline_misses"] = pp_misses;
    j["udp_floor"]["deadline_misses"] = floor_miss_t.size();
    j["deadline_misses"] = misses;
    const std::size_t periods = loop.rtt.size() > first + 1 ? loop.rtt.size() - 1 - first : 0;
    j["loop"]["periods"] = periods;  // from the first answered period on
    j["loop"]["startup_unanswered"] = first - 1;
    j["loop"]["deadline_miss_ratio"] = periods > 0 ? static_cast<double>(misses) / static_cast<double>(periods) : 0.0;
    j["ping_pong"]["deadline_miss_ratio"] =
        pingpong.empty() ? 0.0 : static_cast<double>(pp_misses) / static_cast<double>(pingpong.size());
    std::size_t late_wakeups = 0;
    for (const double w : wakeups) late_wakeups += w > budget_ns;
    j["sched_floor"]["deadline_misses"] = late_wakeups;
    j["floor_misses"] = floor_miss_t.size();
    j["budget_us"] = budget_ns / 1000.0;
  }

  if (!o.raw.empty()) {
    std::ofstream f(o.raw);
    if (!f) throw UsageError("--raw: cannot write " + o.raw);
    f << "kind,k,t_ns,rtt_ns,road_to_plant_ns,plant_to_controller_ns,controller_law_ns,controller_to_plant_ns\n";
    for (std::size_t k = 0; k < loop.rtt.size(); ++k)
      f << "loop," << k << ',' << loop.meas_tx[k] << ',' << loop.rtt[k] << ',' << loop.road_plant[k] << ','
        << loop.plant_controller[k] << ',' << loop.controller[k] << ',' << loop.controller_plant[k] << '\n';
    for (std::size_t k = 0; k < pingpong.size(); ++k)
      f << "ping_pong," << k << ',' << pingpong[k].t_ns << ',' << pingpong[k].rtt_ns << ",,,,\n";
    for (std::size_t k = 0; k < floor.size(); ++k)
      f << "udp_floor," << k << ',' << floor[k].t_ns << ',' << floor[k].rtt_ns << ",,,,\n";
  }
  fs::remove_all(dir);

  if (o.json.on) {
    o.json.write(j.dump(2));
    if (o.json.file.empty()) return;
  }
  auto row = [](const char* name, const Stats& s) {
    fmt::print("  {:<22} {:>8.1f} {:>8.1f} {:>8.1f} {:>8.1f} {:>9.1f} {:>9.1f}  (n = {})\n", name, s.min, s.p50, s.p90,
               s.p99, s.p999, s.max, s.n);
  };
  fmt::print("qcar latency: {} {}, {}, payload {} B, {} samples, {}, load {} worker(s)\n", o.transport,
             o.reliability(), realtime ? fmt::format("{} Hz", o.rate) : "back to back (lockstep)", o.payload, o.samples,
             o.rt_priority > 0 ? fmt::format("SCHED_FIFO {}", o.rt_priority) : std::string("SCHED_OTHER"), o.load);
  fmt::print("  {:<22} {:>8} {:>8} {:>8} {:>8} {:>9} {:>9}   [us]\n", "", "min", "p50", "p90", "p99", "p99.9", "max");
  row("loop round trip", loop_rtt);
  row("  road -> plant", stats_us(trim(loop.road_plant)));
  row("  plant -> controller", stats_us(trim(loop.plant_controller)));
  row("  controller law", stats_us(trim(loop.controller)));
  row("  controller -> plant", stats_us(trim(loop.controller_plant)));
  if (!realtime) row("loop step", step);
  row("DDS ping-pong", pp);
  row("UDP floor", fl);
  row("sched floor wake-up", wake);
  fmt::print("  loop / ping-pong: p50 {:.2f}x, p99 {:.2f}x;  loop / floor: p50 {:.2f}x, p99 {:.2f}x\n",
             j["ratios"]["loop_over_ping_pong_p50"].get<double>(), j["ratios"]["loop_over_ping_pong_p99"].get<double>(),
             j["ratios"]["loop_over_floor_p50"].get<double>(), j["ratios"]["loop_over_floor_p99"].get<double>());
  if (!realtime)
    fmt::print("  lockstep: {:.0f} steps/s; step / ping-pong round trip: p50 {:.2f}x, p99 {:.2f}x\n", steps_per_s,
               j["ratios"]["step_over_ping_pong_p50"].get<double>(), j["ratios"]["step_over_ping_pong_p99"].get<double>());
  if (realtime)
    fmt::print("  deadline ({:.0f} us) misses: loop {} of {} after {} start-up periods before the first answer "
               "({:.2f} %, {} not seen by the floor), ping-pong {}, floor {}, sched floor {}\n",
               budget_ns / 1000.0, j["loop"]["deadline_misses"].get<std::size_t>(), j["loop"]["periods"].get<std::size_t>(),
               j["loop"]["startup_unanswered"].get<std::size_t>(),
               100.0 * j["loop"]["deadline_miss_ratio"].get<double>(),
               j["loop"]["deadline_misses_not_in_floor"].get<std::size_t>(),
               j["ping_pong"]["deadline_misses"].get<std::size_t>(), j["floor_misses"].get<std::size_t>(),
               j["sched_floor"]["deadline_misses"].get<std::size_t>());
  if (realtime)
    fmt::print("  bare ping-pong alone: {} misses, {} not seen by the floor beside it ({} floor misses)\n",
               j["ping_pong"]["deadline_misses"].get<std::size_t>(),
               j["ping_pong"]["deadline_misses_not_in_floor"].get<std::size_t>(),
               j["ping_pong"]["floor_misses"].get<std::size_t>());
}

/// `qcar latency --secure DIR`: what DDS Security costs the loop, side by
/// side in one run: the lockstep loop (steps/s, step p50/p99) and the
/// real-time loop at --rate (round trip p50/p99, deadline misses), each
/// without and with security (same transport, same samples).
void run_security_cost(const LatencyOptions& o) {
  if (o.samples < 10) throw UsageError("--samples must be >= 10");
  if (o.transport == "datasharing") throw UsageError("--secure: data-sharing delivery cannot be secured (shm or udp)");
  try {
    for (const char* id : {"road", "controller-1", "plant"}) {
      std::vector<std::string> unused;
      security::secure_child(o.secure, id, unused);
    }
  } catch (const security::SecurityError& e) {
    throw UsageError(e.what());
  }
  const std::string profiles = idl::find_profiles_file(o.profiles);
  const int domain = o.domain >= 0 ? o.domain : idl::private_domain(7);
  const double rate = o.rate;
  fs::path dir = fs::temp_directory_path() / fmt::format("qcar-latency-{}", getpid());
  fs::create_directories(dir);
  idl::g_stop = false;
  idl::install_stop_handlers();
  nlohmann::json j;
  j["config"] = {{"transport", o.transport}, {"realtime_timing", o.realtime() ? o.timing : "realtime"},
                 {"rate_hz", rate},
                 {"samples", o.samples}, {"keystore", o.secure}};
  struct Row {
    double steps_per_s = 0;
    Stats step, rtt;
    std::size_t misses = 0;
  };
  std::map<std::string, Row> rows;
  for (const bool secured : {false, true}) {
    LatencyOptions lo = o;
    if (!secured) lo.secure.clear();
    const std::string key = secured ? "secured" : "unsecured";
    // lockstep: back to back
    lo.timing = "lockstep";
    const auto ls = run_loop(lo, domain, profiles, dir, 1000.0);
    Row& r = rows[key];
    std::vector<double> steps;
    for (std::size_t k = 1; k + 2 < ls.meas_tx.size(); ++k)
      if (ls.meas_tx[k] > 0 && ls.meas_tx[k + 1] > 0) steps.push_back(static_cast<double>(ls.meas_tx[k + 1] - ls.meas_tx[k]));
    r.step = stats_us(steps);
    if (ls.meas_tx.size() > 3 && ls.meas_tx[ls.meas_tx.size() - 2] > ls.meas_tx[1])
      r.steps_per_s = static_cast<double>(ls.meas_tx.size() - 3) * 1e9 /
                      static_cast<double>(ls.meas_tx[ls.meas_tx.size() - 2] - ls.meas_tx[1]);
    // real time at the rate
    lo.timing = o.realtime() ? o.timing : "realtime";
    const auto rt = run_loop(lo, domain, profiles, dir, rate);
    std::vector<double> rtt(rt.rtt.size() > 2 ? rt.rtt.begin() + 1 : rt.rtt.begin(),
                            rt.rtt.size() > 2 ? rt.rtt.end() - 1 : rt.rtt.end());
    const double budget_ns = o.budget * 1e9 / rate;
    for (const double v : rtt)
      if (!(v > 0) || v > budget_ns) ++r.misses;
    r.rtt = stats_us(rtt);
    j[key] = {{"lockstep", {{"steps_per_s", r.steps_per_s}, {"step_us", to_json(r.step)}}},
              {"realtime", {{"rtt_us", to_json(r.rtt)}, {"deadline_misses", r.misses}}}};
  }
  fs::remove_all(dir);
  const Row &u = rows["unsecured"], &s = rows["secured"];
  j["secured_over_unsecured"] = {{"lockstep_steps_per_s", u.steps_per_s > 0 ? s.steps_per_s / u.steps_per_s : 0.0},
                                 {"realtime_rtt_p50", u.rtt.p50 > 0 ? s.rtt.p50 / u.rtt.p50 : 0.0},
                                 {"realtime_rtt_p99", u.rtt.p99 > 0 ? s.rtt.p99 / u.rtt.p99 : 0.0}};
  if (o.json.on) {
    o.json.write(j.dump(2));
    if (o.json.file.empty()) return;
  }
  fmt::print("qcar latency --secure {}: {} {}, {} samples per loop\n", o.secure, o.transport,
             o.realtime() ? o.timing : "realtime", o.samples);
  fmt::print("  {:<34} {:>12} {:>12} {:>8}\n", "", "unsecured", "secured", "ratio");
  auto line = [](const char* name, double a, double b) {
    fmt::print("  {:<34} {:>12.1f} {:>12.1f} {:>7.2f}x\n", name, a, b, a > 0 ? b / a : 0.0);
  };
  line("lockstep steps/s", u.steps_per_s, s.steps_per_s);
  line("lockstep step p50 [us]", u.step.p50, s.step.p50);
  line("lockstep step p99 [us]", u.step.p99, s.step.p99);
  line(fmt::format("real time {} Hz round trip p50 [us]", rate).c_str(), u.rtt.p50, s.rtt.p50);
  line(fmt::format("real time {} Hz round trip p99 [us]", rate).c_str(), u.rtt.p99, s.rtt.p99);
  fmt::print("  {:<34} {:>12} {:>12}\n", "real time deadline misses", u.misses, s.misses);
}

}  // namespace

void add_latency_command(CLI::App& app) {
  auto o = std::make_shared<LatencyOptions>();
  auto* sub = app.add_subcommand("latency",
                                 "Loop round trip and legs over DDS vs a bare Fast DDS ping-pong and a raw UDP floor");
  sub->add_option("--transport", o->transport, "shm | udp | datasharing")
      ->check(CLI::IsMember({"shm", "udp", "datasharing"}));
  sub->add_option("--timing", o->timing,
                  "Timing mode, as every qcar executable: lockstep (each exchange starts when the previous one ends; "
                  "reliable) | realtime (paced at --rate, best effort) | realtime_reliable (paced, reliable)")
      ->check(CLI::IsMember({"lockstep", "realtime", "realtime_reliable"}))
      ->capture_default_str();
  sub->add_option("--rate", o->rate, "Control rate [Hz]: the pace in real time, the processes' control rate in lockstep")
      ->check(CLI::Range(1.0, 20000.0))
      ->capture_default_str();
  sub->add_option("--samples", o->samples, "Round trips per measurement");
  sub->add_option("--payload", o->payload, "Ping-pong and UDP payload [bytes]");
  sub->add_option("--raw", o->raw, "Write every sample to a CSV file");
  idl::add_json_option(*sub, o->json, "the figures (keys loop, ping_pong, udp_floor with rtt_us)");
  sub->add_option("--spin", o->spin,
                  "[s] the plant's and the ping-pong's poll for the answer before blocking (qcar-plant --spin, "
                  "default 0: block at once)")
      ->check(CLI::Range(0.0, 0.02));
  sub->add_option("--profiles", o->profiles, "QoS profiles XML");
  sub->add_option("--hosts", o->hosts, "none | netns: pinger, echo, road, controller, plant each on a host of its own (as root, --transport udp)")
      ->check(CLI::IsMember({"none", "netns"}));
  sub->add_option("--domain", o->domain, "DDS domain id (default: a private one; the loop uses the next one when given, else another private one)")
      ->check(CLI::Range(0, 231));
  sub->add_option("--secure", o->secure,
                  "Keystore DIR: the loop without and with DDS Security side by side, lockstep and real time "
                  "(identities road, controller-1, plant)");
  sub->add_option("--load", o->load,
                  "CPU-bound workers (forked, spinning at the default policy) beside the measurement, 0-64")
      ->check(CLI::Range(0, 64))
      ->capture_default_str();
  sub->add_option("--rt-priority", o->rt_priority,
                  "SCHED_FIFO priority for the loop's processes, the ping-pong, the UDP echo and the scheduling "
                  "floor's timer, memory locked (docs/realtime.md); 0: off")
      ->check(CLI::Range(0, 99))
      ->capture_default_str();
  sub->callback([o] { o->secure.empty() ? run_latency(*o) : run_security_cost(*o); });
}

}  // namespace qcar::app
