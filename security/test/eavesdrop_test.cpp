// Eavesdropping: the plant on one network host, the
// controller and the road on another (two network namespaces joined by a
// veth pair, UDP transport: shared memory would carry same-host traffic
// where no capture sees it), and a packet socket (AF_PACKET) on the second
// host's veth captures every frame of the run. The unsecured run's capture
// has the plaintext (the type name in discovery, a measurement's p1 = 1e7 Pa
// as its CDR bytes); the secured run's has neither, though it carried the
// whole run (RTPS headers seen, the lockstep plant finished, which needs
// every command across the link).
//
// Needs root (ip netns, AF_PACKET). The namespaces are named with the pid
// and removed on every exit path (also those a crashed earlier run left).
#include <arpa/inet.h>
#include <fcntl.h>
#include <linux/if_packet.h>
#include <net/ethernet.h>
#include <net/if.h>
#include <poll.h>
#include <sched.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "qcar/idl/dds.h"
#include "qcar/idl/launch.h"
#include "qcar/security/keystore.h"

namespace qi = qcar::idl;
namespace qs = qcar::security;
namespace fs = std::filesystem;
using namespace std::chrono_literals;

namespace {

std::string bin(const std::string& name) { return qi::find_binary(name, QCAR_BIN_DIR); }

std::string slurp(const fs::path& path) {
  std::ifstream f(path);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

/// Runs `ip ARGS`; the exit code (-1 when it cannot be started). Never throws.
int ip(const std::vector<std::string>& args, const std::string& log) noexcept {
  try {
    qi::Process p("/usr/sbin/ip", args, log);
    const auto c = p.wait(10s);
    return c ? *c : p.stop();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ip: %s\n", e.what());
    return -1;
  }
}

/// Two network namespaces ("hosts") joined by a veth pair, 10.77.0.1 and
/// 10.77.0.2 (inside the namespaces only), a default route on the veth for
/// Fast DDS's multicast discovery. Removed in the destructor.
struct TwoHosts {
  std::string a, b, va, vb, log;
  bool ok = false;
  explicit TwoHosts(const std::string& logfile) : log(logfile) {
    const std::string id = std::to_string(getpid());
    a = "qcar-sec-" + id + "-a";
    b = "qcar-sec-" + id + "-b";
    va = "qsv" + id + "a";  // interface names: at most 15 characters
    vb = "qsv" + id + "b";
    teardown();
    sweep_dead();
    ok = ip({"netns", "add", a}, log) == 0 && ip({"netns", "add", b}, log) == 0 &&
         ip({"link", "add", va, "netns", a, "type", "veth", "peer", "name", vb, "netns", b}, log) == 0 &&
         ip({"-n", a, "addr", "add", "10.77.0.1/24", "dev", va}, log) == 0 &&
         ip({"-n", b, "addr", "add", "10.77.0.2/24", "dev", vb}, log) == 0 &&
         ip({"-n", a, "link", "set", "lo", "up"}, log) == 0 && ip({"-n", b, "link", "set", "lo", "up"}, log) == 0 &&
         ip({"-n", a, "link", "set", va, "up"}, log) == 0 && ip({"-n", b, "link", "set", vb, "up"}, log) == 0 &&
         ip({"-n", a, "route", "add", "default", "dev", va}, log) == 0 &&
         ip({"-n", b, "route", "add", "default", "dev", vb}, log) == 0;
  }
  ~TwoHosts() {
    teardown();
    std::error_code ec;
    fs::remove(log, ec);
  }
  /// Removes the namespaces of earlier test processes that died before their teardown.
  void sweep_dead() const {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator("/run/netns", ec)) {
      const std::string n = e.path().filename().string();
      if (n.rfind("qcar-sec-", 0) != 0) continue;
      const long pid = std::strtol(n.c_str() + 9, nullptr, 10);
      if (pid > 0 && kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH) ip({"netns", "del", n}, log);
    }
  }
  void teardown() {
    if (fs::exists("/run/netns/" + a)) ip({"netns", "del", a}, log);
    if (fs::exists("/run/netns/" + b)) ip({"netns", "del", b}, log);
  }
  /// `ip netns exec NS binary args...`
  std::vector<std::string> in(const std::string& ns, const std::string& binary,
                              const std::vector<std::string>& args) const {
    std::vector<std::string> v = {"netns", "exec", ns, binary};
    v.insert(v.end(), args.begin(), args.end());
    return v;
  }
};

/// Captures every frame on interface `ifname` of namespace `ns` (a thread
/// that joined the namespace) until stopped.
class Capture {
 public:
  Capture(const std::string& ns, const std::string& ifname) {
    th_ = std::thread([this, ns, ifname] { loop(ns, ifname); });
    while (!ready_.load() && error_.empty()) std::this_thread::sleep_for(5ms);
  }
  ~Capture() { stop(); }
  void stop() {
    stop_ = true;
    if (th_.joinable()) th_.join();
  }
  const std::string& bytes() const { return bytes_; }
  std::size_t frames() const { return frames_; }
  std::string error() const { return error_; }

 private:
  void loop(const std::string& ns, const std::string& ifname) {
    const int nsfd = open(("/run/netns/" + ns).c_str(), O_RDONLY | O_CLOEXEC);
    if (nsfd < 0 || setns(nsfd, CLONE_NEWNET) != 0) {
      error_ = "cannot join namespace " + ns + ": " + std::strerror(errno);
      return;
    }
    close(nsfd);
    const int s = socket(AF_PACKET, SOCK_RAW | SOCK_CLOEXEC, htons(ETH_P_ALL));
    if (s < 0) {
      error_ = std::string("AF_PACKET socket: ") + std::strerror(errno);
      return;
    }
    sockaddr_ll sll{};
    sll.sll_family = AF_PACKET;
    sll.sll_protocol = htons(ETH_P_ALL);
    sll.sll_ifindex = static_cast<int>(if_nametoindex(ifname.c_str()));
    if (sll.sll_ifindex == 0 || bind(s, reinterpret_cast<sockaddr*>(&sll), sizeof sll) != 0) {
      error_ = "bind to " + ifname + ": " + std::strerror(errno);
      close(s);
      return;
    }
    ready_ = true;
    std::vector<char> buf(70000);
    while (!stop_) {
      pollfd p{s, POLLIN, 0};
      if (poll(&p, 1, 50) <= 0) continue;
      const ssize_t n = recv(s, buf.data(), buf.size(), 0);
      if (n > 0) {
        bytes_.append(buf.data(), static_cast<std::size_t>(n));
        ++frames_;
      }
    }
    close(s);
  }
  std::thread th_;
  std::atomic<bool> stop_{false}, ready_{false};
  std::string bytes_, error_;
  std::size_t frames_ = 0;
};

std::size_t count(const std::string& hay, const std::string& needle) {
  std::size_t n = 0;
  for (auto p = hay.find(needle); p != std::string::npos; p = hay.find(needle, p + 1)) ++n;
  return n;
}

struct Captured {
  std::string bytes;
  std::size_t frames = 0;
  int plant_code = -1;
};

Captured run_across_hosts(const TwoHosts& h, const std::string& keystore, const fs::path& dir) {
  Captured out;
  const int domain = qi::private_domain(71);
  auto args = [&](const std::string& identity, std::vector<std::string> extra) {
    std::vector<std::string> v = {"--domain", std::to_string(domain), "--profiles", QCAR_PROFILES_FILE,
                                  "--transport", "udp"};
    if (!keystore.empty()) v.insert(v.end(), {"--secure", keystore, "--identity", identity});
    v.insert(v.end(), extra.begin(), extra.end());
    return v;
  };
  Capture cap(h.b, h.vb);
  EXPECT_EQ(cap.error(), "");
  {
    qi::Process road("/usr/sbin/ip", h.in(h.b, bin("qcar-road"), args("road", {})), (dir / "road.log").string());
    qi::Process ctl("/usr/sbin/ip", h.in(h.b, bin("qcar-controller"), args("controller-1", {})),
                    (dir / "controller.log").string());
    qi::Process plant("/usr/sbin/ip", h.in(h.a, bin("qcar-plant"), args("plant", {"--duration", "0.5"})),
                      (dir / "plant.log").string());
    const auto c = plant.wait(60s);
    out.plant_code = c ? *c : plant.stop();
    ctl.wait(5s);
    road.wait(5s);
  }
  cap.stop();
  out.bytes = cap.bytes();
  out.frames = cap.frames();
  return out;
}

TEST(Eavesdrop, SecuredRunShowsNoPlaintextOnTheWireWhileTheUnsecuredOneDoes) {
  ASSERT_EQ(geteuid(), 0u) << "this test makes network namespaces: run it as root (CI does)";
  const fs::path dir = fs::temp_directory_path() / ("qcar-eavesdrop-" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "u");
  fs::create_directories(dir / "s");
  const std::string ks = (dir / "ks").string();
  qs::init_keystore(ks);
  qs::add_identity(ks, "plant", qs::Role::Plant);
  qs::add_identity(ks, "road", qs::Role::Road);
  qs::add_identity(ks, "controller-1", qs::Role::Controller);

  TwoHosts hosts((fs::temp_directory_path() / ("qcar-eavesdrop-ip-" + std::to_string(getpid()) + ".log")).string());
  ASSERT_TRUE(hosts.ok) << slurp(hosts.log);

  // A measurement's p1 at rest, 1e7 Pa, as the little-endian CDR double.
  const double p1 = 1e7;
  const std::string p1_bytes(reinterpret_cast<const char*>(&p1), sizeof p1);
  // The type name is in discovery (SEDP) only. (Not the topic name: the
  // authentication handshake carries each side's permissions document, which
  // lists topic names, in plaintext, as DDS Security specifies; see
  // docs/security.md.)
  const std::string type = "qcar::msg::Measurement";

  const Captured plain = run_across_hosts(hosts, "", dir / "u");
  ASSERT_EQ(plain.plant_code, 0) << slurp(dir / "u/plant.log");
  EXPECT_GT(count(plain.bytes, "RTPS"), 500u) << "the capture saw too little of the unsecured run";
  EXPECT_GT(count(plain.bytes, p1_bytes), 100u) << "control case: the measurements' plaintext must be on the wire";
  EXPECT_GT(count(plain.bytes, type), 0u) << "control case: discovery names the type in plaintext";

  const Captured sec = run_across_hosts(hosts, ks, dir / "s");
  ASSERT_EQ(sec.plant_code, 0) << slurp(dir / "s/plant.log");
  EXPECT_NE(slurp(dir / "s/plant.log").find("authenticated by plant"), std::string::npos);
  EXPECT_GT(count(sec.bytes, "RTPS"), 500u) << "the capture saw too little of the secured run";
  EXPECT_EQ(count(sec.bytes, p1_bytes), 0u) << "a measurement's plaintext is on the wire of the secured run";
  EXPECT_EQ(count(sec.bytes, type), 0u) << "discovery (a type name) is on the wire of the secured run in plaintext";
  std::printf("captured: unsecured %zu frames, %zu bytes (p1 pattern %zu times); secured %zu frames, %zu bytes (0)\n",
              plain.frames, plain.bytes.size(), count(plain.bytes, p1_bytes), sec.frames, sec.bytes.size());
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

}  // namespace
