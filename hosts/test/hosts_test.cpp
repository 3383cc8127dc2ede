// qcar::hosts: real namespaces, a real bridge, real UDP datagrams between
// them, counted by sockets this test opens inside the hosts (in_host), and
// real iptables rules. As root; a test that cannot make hosts fails with the
// reason (unavailable_reason()), none skips.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "qcar/hosts/hosts.h"

namespace qh = qcar::hosts;
using namespace std::chrono_literals;

namespace {

#define REQUIRE_HOSTS()                                                                   \
  do {                                                                                    \
    const auto why = qh::unavailable_reason();                                            \
    ASSERT_TRUE(why.empty()) << "test hosts cannot be made on this machine: " << why;      \
  } while (0)

struct Socket {
  int fd = -1;
  ~Socket() {
    if (fd >= 0) close(fd);
  }
};

/// A UDP socket bound to port inside `host` (optionally joined to `group`).
void open_rx(const qh::Network& net, const std::string& host, Socket& s, int port, const char* group = nullptr) {
  net.in_host(host, [&] {
    s.fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    ASSERT_GE(s.fd, 0);
    int one = 1, big = 8 << 20;
    setsockopt(s.fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    setsockopt(s.fd, SOL_SOCKET, SO_RCVBUFFORCE, &big, sizeof big);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_ANY);
    ASSERT_EQ(bind(s.fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0) << strerror(errno);
    if (group) {
      ip_mreq m{};
      inet_pton(AF_INET, group, &m.imr_multiaddr);
      inet_pton(AF_INET, net.host(host).ip.c_str(), &m.imr_interface);
      ASSERT_EQ(setsockopt(s.fd, IPPROTO_IP, IP_ADD_MEMBERSHIP, &m, sizeof m), 0) << strerror(errno);
    }
  });
}

void open_tx(const qh::Network& net, const std::string& host, Socket& s) {
  net.in_host(host, [&] {
    s.fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    ASSERT_GE(s.fd, 0);
    in_addr ifa{};
    inet_pton(AF_INET, net.host(host).ip.c_str(), &ifa);
    setsockopt(s.fd, IPPROTO_IP, IP_MULTICAST_IF, &ifa, sizeof ifa);
  });
}

/// Sends n numbered datagrams from `from` to dst:port, one every `gap`; returns,
/// per datagram, whether each receiver got it.
std::vector<std::vector<bool>> send_count(const qh::Network& net, const std::string& from, const std::string& dst,
                                          std::vector<Socket*> rx, int port, int n,
                                          std::chrono::microseconds gap = 100us,
                                          const std::function<void(int)>& at_each = {}) {
  Socket tx;
  open_tx(net, from, tx);
  std::vector<std::vector<bool>> got(rx.size(), std::vector<bool>(static_cast<std::size_t>(n), false));
  std::atomic<bool> done{false};
  std::vector<std::thread> readers;
  for (std::size_t r = 0; r < rx.size(); ++r)
    readers.emplace_back([&, r] {
      pollfd p{rx[r]->fd, POLLIN, 0};
      for (;;) {
        const int k = poll(&p, 1, 20);
        if (k <= 0) {
          if (done) return;
          continue;
        }
        std::int32_t seq = -1;
        if (recv(rx[r]->fd, &seq, sizeof seq, 0) == sizeof seq && seq >= 0 && seq < n) got[r][static_cast<std::size_t>(seq)] = true;
      }
    });
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  inet_pton(AF_INET, dst.c_str(), &a.sin_addr);
  auto next = std::chrono::steady_clock::now();
  for (std::int32_t i = 0; i < n; ++i) {
    if (at_each) at_each(i);
    sendto(tx.fd, &i, sizeof i, 0, reinterpret_cast<sockaddr*>(&a), sizeof a);
    next += gap;
    std::this_thread::sleep_until(next);
  }
  std::this_thread::sleep_for(100ms);
  done = true;
  for (auto& t : readers) t.join();
  return got;
}

std::size_t lost(const std::vector<bool>& g) { return static_cast<std::size_t>(std::count(g.begin(), g.end(), false)); }

bool netns_exists(const std::string& name) {
  const auto out = qh::run_command({"ip", "netns", "list"}, false);
  return out.find(name) != std::string::npos;
}
bool link_exists(const std::string& name) {
  int code = 0;
  qh::run_command({"ip", "link", "show", name}, false, &code);
  return code == 0;
}

}  // namespace

TEST(Hosts, UnicastAndMulticastBetweenHostsAndEverythingRemoved) {
  REQUIRE_HOSTS();
  std::string prefix, bridge;
  {
    qh::Network net({"a", "b", "c"});
    prefix = net.prefix();
    bridge = net.bridge();
    EXPECT_NE(prefix.find(std::to_string(getpid())), std::string::npos) << "the owner's pid is in the names";
    ASSERT_TRUE(netns_exists(prefix + "a"));
    ASSERT_TRUE(link_exists(bridge));
    Socket rb, rc;
    open_rx(net, "b", rb, 7001);
    auto uni = send_count(net, "a", net.host("b").ip, {&rb}, 7001, 300);
    EXPECT_EQ(lost(uni[0]), 0u) << "unicast a -> b";
    Socket mb, mc;
    open_rx(net, "b", mb, 7002, "239.255.0.1");
    open_rx(net, "c", mc, 7002, "239.255.0.1");
    auto multi = send_count(net, "a", "239.255.0.1", {&mb, &mc}, 7002, 300);
    EXPECT_EQ(lost(multi[0]), 0u) << "multicast a -> b";
    EXPECT_EQ(lost(multi[1]), 0u) << "multicast a -> c";
    // Each host is its own stack: c's port 7001 is not b's.
    EXPECT_EQ(net.exec("c", {"ip", "-4", "-o", "addr", "show", "dev", "eth0"}).find(net.host("b").ip + "/"),
              std::string::npos);
  }
  EXPECT_FALSE(netns_exists(prefix)) << "namespaces left behind";
  EXPECT_FALSE(link_exists(bridge)) << "bridge left behind";
}

TEST(Hosts, BadInputIsNamed) {
  REQUIRE_HOSTS();
  try {
    qh::Network net({"a", "a"});
    FAIL() << "a duplicate host name was accepted";
  } catch (const qh::HostsError& e) {
    EXPECT_NE(std::string(e.what()).find("'a' given twice"), std::string::npos) << e.what();
  }
  qh::Network net({"a", "b"});
  EXPECT_THROW(net.loss("a", "b", 1.5), qh::HostsError);
  EXPECT_THROW(net.partition("a", "zz"), qh::HostsError);
}

// 4000 datagrams each way: at p = 0.05 the count lost is 200 +- 14 (one
// sigma), at 0.20 800 +- 25; the bands are +- 6 sigma and exclude 0 and each other.
TEST(Hosts, RandomLossAt5And20PercentBetweenTwoHostsOnly) {
  REQUIRE_HOSTS();
  qh::Network net({"a", "b", "c"});
  Socket rb, rc;
  open_rx(net, "b", rb, 7010);
  open_rx(net, "c", rc, 7010);
  const int n = 4000;
  struct Case {
    double p;
    std::size_t lo, hi;
  };
  for (const Case c : {Case{0.05, 117, 283}, Case{0.20, 648, 952}}) {
    SCOPED_TRACE(c.p);
    {
      auto f = net.loss("a", "b", c.p);
      const auto ab = send_count(net, "a", net.host("b").ip, {&rb}, 7010, n, 20us);
      const auto ac = send_count(net, "a", net.host("c").ip, {&rc}, 7010, 1000, 20us);
      EXPECT_GE(lost(ab[0]), c.lo);
      EXPECT_LE(lost(ab[0]), c.hi);
      EXPECT_EQ(lost(ac[0]), 0u) << "a -> c is not faulted";
      Socket ra;
      open_rx(net, "a", ra, 7011);
      const auto ba = send_count(net, "b", net.host("a").ip, {&ra}, 7011, n, 20us);
      EXPECT_GE(lost(ba[0]), c.lo) << "b -> a";
      EXPECT_LE(lost(ba[0]), c.hi) << "b -> a";
    }
    const auto after = send_count(net, "a", net.host("b").ip, {&rb}, 7010, 1000, 20us);
    EXPECT_EQ(lost(after[0]), 0u) << "the fault was not removed";
  }
  {
    auto f = net.link_loss("b", 0.20);
    const auto ab = send_count(net, "a", net.host("b").ip, {&rb}, 7010, n, 20us);
    EXPECT_GE(lost(ab[0]), 648u);
    EXPECT_LE(lost(ab[0]), 952u);
  }
}

// Burst loss: 100 ms dropped every 300 ms, one datagram a millisecond for
// 1.5 s: about a third lost, in a few long runs (random loss at that rate
// would give hundreds of runs of one or two).
TEST(Hosts, BurstLossDropsInRuns) {
  REQUIRE_HOSTS();
  qh::Network net({"a", "b"});
  Socket rb;
  open_rx(net, "b", rb, 7020);
  std::vector<std::vector<bool>> got;
  {
    auto f = net.burst_loss("a", "b", 100ms, 200ms);
    got = send_count(net, "a", net.host("b").ip, {&rb}, 7020, 1500, 1000us);
  }
  std::size_t runs = 0, longest = 0, cur = 0;
  for (bool g : got[0]) {
    if (!g) {
      if (cur++ == 0) ++runs;
      longest = std::max(longest, cur);
    } else {
      cur = 0;
    }
  }
  const auto l = lost(got[0]);
  // Each toggle is a process start (a few ms, more on a loaded machine): the
  // bands allow for it; random loss or none at all is far outside them.
  EXPECT_GE(l, 250u);
  EXPECT_LE(l, 900u);
  EXPECT_GE(runs, 3u) << "fewer bursts than 1.5 s of a 300 ms cycle holds";
  EXPECT_LE(runs, 8u) << "losses not in bursts";
  EXPECT_GE(longest, 70u);
  EXPECT_LE(longest, 300u);
}

// A link down for 1 s and back: the datagrams of that second are lost, those
// before and after arrive (the host kept its address and routes).
TEST(Hosts, LinkDownForOneSecondAndBack) {
  REQUIRE_HOSTS();
  qh::Network net({"a", "b"});
  Socket rb;
  open_rx(net, "b", rb, 7030);
  qh::Fault down;
  // 3 s of datagrams at 1 ms: the link goes down at 0.5 s for 1 s. Bringing it
  // back is an `ip link set up` (a fork and exec): under CI's load that took
  // up to half a second more, so the last second is the "back" window.
  const auto got = send_count(net, "a", net.host("b").ip, {&rb}, 7030, 3000, 1000us, [&](int i) {
    if (i == 500) down = net.link_down_for("b", 1000ms);
  });
  down.clear();
  std::size_t before = 0, after = 0;
  for (int i = 0; i < 450; ++i) before += got[0][static_cast<std::size_t>(i)] ? 0 : 1;
  for (int i = 2750; i < 3000; ++i) after += got[0][static_cast<std::size_t>(i)] ? 0 : 1;
  EXPECT_EQ(before, 0u);
  EXPECT_EQ(after, 0u) << "the link did not come back";
  // 1000 of the datagrams fall in that second when the sender keeps its 1 ms
  // pace; on a loaded machine it falls behind and sends fewer in it, and the
  // link may come back up to a second late.
  EXPECT_GE(lost(got[0]), 600u);
  EXPECT_LE(lost(got[0]), 2000u);
}

TEST(Hosts, PartitionBlocksBothWaysAndHeals) {
  REQUIRE_HOSTS();
  qh::Network net({"a", "b", "c"});
  Socket ra, rb, rc;
  open_rx(net, "a", ra, 7040);
  open_rx(net, "b", rb, 7040);
  open_rx(net, "c", rc, 7040);
  {
    auto f = net.partition("a", "b");
    EXPECT_EQ(lost(send_count(net, "a", net.host("b").ip, {&rb}, 7040, 200)[0]), 200u);
    EXPECT_EQ(lost(send_count(net, "b", net.host("a").ip, {&ra}, 7040, 200)[0]), 200u);
    EXPECT_EQ(lost(send_count(net, "a", net.host("c").ip, {&rc}, 7040, 200)[0]), 0u);
  }
  EXPECT_EQ(lost(send_count(net, "a", net.host("b").ip, {&rb}, 7040, 200)[0]), 0u);
}

TEST(Hosts, MulticastBlockedUnicastPasses) {
  REQUIRE_HOSTS();
  qh::Network net({"a", "b"});
  Socket mb, ub;
  open_rx(net, "b", mb, 7050, "239.255.0.1");
  open_rx(net, "b", ub, 7051);
  auto f = net.block_multicast();
  EXPECT_EQ(lost(send_count(net, "a", "239.255.0.1", {&mb}, 7050, 200)[0]), 200u);
  EXPECT_EQ(lost(send_count(net, "a", net.host("b").ip, {&ub}, 7051, 200)[0]), 0u);
}

// The janitor: an owner SIGKILLed with its hosts up leaves nothing behind.
TEST(Hosts, JanitorRemovesTheHostsOfAKilledOwner) {
  REQUIRE_HOSTS();
  int ready[2];
  ASSERT_EQ(pipe(ready), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    close(ready[0]);
    try {
      qh::Network net({"a", "b"});
      const std::string t = net.tag() + "\n";
      (void)!write(ready[1], t.data(), t.size());
      for (;;) pause();
    } catch (...) {
      _exit(3);
    }
  }
  close(ready[1]);
  std::string tag;
  for (char c = 0; read(ready[0], &c, 1) == 1 && c != '\n';) tag += c;
  close(ready[0]);
  ASSERT_FALSE(tag.empty()) << "the child could not make its hosts";
  const std::string prefix = "qcar" + tag + "-";
  ASSERT_TRUE(netns_exists(prefix + "a"));
  kill(child, SIGKILL);
  waitpid(child, nullptr, 0);
  const auto end = std::chrono::steady_clock::now() + 5s;
  while ((netns_exists(prefix) || link_exists("qb" + tag)) &&
         std::chrono::steady_clock::now() < end)
    std::this_thread::sleep_for(20ms);
  EXPECT_FALSE(netns_exists(prefix)) << "the janitor left the namespaces";
  EXPECT_FALSE(link_exists("qb" + tag)) << "the janitor left the bridge";
}

// cleanup_stale(): a pid-tagged network without teardown whose owner ended.
TEST(Hosts, CleanupStaleRemovesNetworksOfDeadOwners) {
  REQUIRE_HOSTS();
  int tagp[2];
  ASSERT_EQ(pipe(tagp), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    close(tagp[0]);
    try {
      qh::NetworkOptions o;
      o.teardown = false;
      qh::Network net({"a"}, o);
      const std::string t = net.tag() + "\n";
      (void)!write(tagp[1], t.data(), t.size());
      _exit(0);
    } catch (...) {
      _exit(3);
    }
  }
  int st = 0;
  waitpid(child, &st, 0);
  ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0);
  close(tagp[1]);
  std::string tag;
  for (char c = 0; read(tagp[0], &c, 1) == 1 && c != '\n';) tag += c;
  close(tagp[0]);
  ASSERT_EQ(tag.rfind(std::to_string(child) + "n", 0), 0u) << tag;
  ASSERT_TRUE(netns_exists("qcar" + tag + "-a"));
  bool listed_stale = false;
  for (const auto& n : qh::list_networks())
    if (n.tag == tag) listed_stale = n.stale;
  EXPECT_TRUE(listed_stale);
  const auto removed = qh::cleanup_stale();
  EXPECT_NE(std::find(removed.begin(), removed.end(), "qcar" + tag + "-a"), removed.end());
  EXPECT_FALSE(netns_exists("qcar" + tag + "-a"));
  EXPECT_FALSE(link_exists("qb" + tag));
}
