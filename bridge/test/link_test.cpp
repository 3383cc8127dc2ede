// The UDP link's two ends over loopback: sequence rules and counters against
// a hand-driven peer socket, and a PcLink <-> FaultRelay <-> RigLink loop with
// loss, duplicates, reordering and corruption counted on both sides, and the
// watchdog tripping and recovering through a blackout.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <mutex>
#include <thread>
#include <vector>

#include "qcar/bridge/rig_link.h"

namespace qb = qcar::bridge;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using Bytes = std::vector<std::uint8_t>;

namespace {

/// A plain UDP socket on 127.0.0.1 playing the other end by hand.
class Peer {
 public:
  Peer() {
    fd_ = ::socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (fd_ < 0 || ::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0)
      throw std::runtime_error("test peer: cannot bind");
  }
  ~Peer() { ::close(fd_); }
  std::uint16_t port() const {
    sockaddr_in a{};
    socklen_t len = sizeof a;
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    return ntohs(a.sin_port);
  }
  /// Receives one datagram (within 2 s) and remembers its sender.
  Bytes recv() {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, 2000) != 1) return {};
    Bytes b(4096);
    socklen_t len = sizeof from_;
    const ssize_t n = ::recvfrom(fd_, b.data(), b.size(), 0, reinterpret_cast<sockaddr*>(&from_), &len);
    b.resize(n > 0 ? static_cast<std::size_t>(n) : 0);
    return b;
  }
  void send_to(const Bytes& b, std::uint16_t port) {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(port);
    ::sendto(fd_, b.data(), b.size(), 0, reinterpret_cast<sockaddr*>(&a), sizeof a);
  }
  /// Sends to whoever sent the last received datagram.
  void reply(const Bytes& b) {
    ::sendto(fd_, b.data(), b.size(), 0, reinterpret_cast<sockaddr*>(&from_), sizeof from_);
  }

 private:
  int fd_ = -1;
  sockaddr_in from_{};
};

qb::MeasurementFrame measurement(std::uint64_t rig, std::uint64_t seq) {
  qb::MeasurementFrame m;
  m.rig = rig;
  m.seq = seq;
  m.rig_time_ns = static_cast<std::int64_t>(seq) * 1'000'000 + 17;
  m.t = static_cast<double>(seq) * 1e-3;
  m.xr = 1e-4 * static_cast<double>(seq);
  m.xb = -2e-4 * static_cast<double>(seq);
  m.xw = 3e-4 * static_cast<double>(seq);
  m.vb = 0.5;
  m.vw = -0.5;
  m.fhyd = 100.0 + static_cast<double>(seq);
  m.p1 = 2.0e6 + static_cast<double>(seq);
  m.p2 = 1.0e6 - static_cast<double>(seq);
  m.ab = 0.25;
  m.xs = 1e-6;
  return m;
}

/// What the test's PC answers to measurement `m`.
qb::CommandFrame answer(const qb::MeasurementFrame& m) {
  qb::CommandFrame c;
  c.seq = m.seq;
  c.rig_time_ns = m.rig_time_ns;
  c.rig = m.rig;
  c.ua = 0.001 * static_cast<double>(m.seq % 1000) - 0.5;
  c.controller = 4242;
  c.road_valid = true;
  c.road_t = m.t + 1e-3;
  c.road_xr = m.xr;
  c.road_vr = 0.1;
  return c;
}

qb::CommandFrame command(std::uint64_t rig, std::uint64_t seq, std::int64_t rig_time_ns,
                         double ua = 1.25) {
  qb::CommandFrame c;
  c.rig = rig;
  c.seq = seq;
  c.rig_time_ns = rig_time_ns;
  c.ua = ua;
  return c;
}

bool same_content(const qb::MeasurementFrame& got, const qb::MeasurementFrame& sent) {
  qb::MeasurementFrame a = got, b = sent;
  a.flags = b.flags = 0;  // the rig sets the watchdog bit
  a.last_rtt_ns = b.last_rtt_ns = 0;  // filled by RigLink
  a.rejected_commands = b.rejected_commands = 0;
  return a == b;
}

}  // namespace

// ------------------------------------------------------------ addresses ----

TEST(Addresses, BadRigAddressIsRefusedNamingIt) {
  for (const char* bad : {"127.0.0.1", "127.0.0.1:", ":5000", "127.0.0.1:99999", "127.0.0.1:50x0",
                          "127.0.0.1:0"}) {
    try {
      qb::PcLink link(bad, 1);
      ADD_FAILURE() << "accepted " << bad;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
    }
  }
}

TEST(Addresses, BusyBindPortIsRefusedNamingIt) {
  qb::RigLink first("127.0.0.1:0", 1);
  const std::string addr = "127.0.0.1:" + std::to_string(first.port());
  try {
    qb::RigLink second(addr, 1);
    ADD_FAILURE() << "bound twice to " << addr;
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(addr), std::string::npos) << e.what();
  }
}

TEST(Addresses, PortZeroPicksOne) {
  qb::RigLink rig("0.0.0.0:0", 1);
  EXPECT_NE(rig.port(), 0);
  EXPECT_FALSE(rig.has_peer());
  qb::FaultRelay relay(0, "127.0.0.1:" + std::to_string(rig.port()), {}, {});
  EXPECT_NE(relay.port(), 0);
}

// ------------------------------------------------------------- PC side -----

TEST(PcLink, SendsHelloUntilMeasurementsArriveThenCountsEveryRejection) {
  Peer rig;
  qb::PcLink pc("127.0.0.1:" + std::to_string(rig.port()), 7, 500);
  EXPECT_FALSE(pc.wait_measurement(20ms).has_value());
  EXPECT_EQ(pc.counters().hellos, 1u);
  const Bytes hello = rig.recv();
  const qb::Decoded h = qb::decode(hello.data(), hello.size());
  ASSERT_EQ(h.error, qb::DecodeError::None);
  ASSERT_EQ(h.type, qb::FrameType::Hello);
  EXPECT_EQ(h.hello.rig, 7u);
  EXPECT_EQ(h.hello.period_us, 500u);

  // Nothing arrives: the HELLO is repeated every 100 ms.
  EXPECT_FALSE(pc.wait_measurement(250ms).has_value());
  EXPECT_GE(pc.counters().hellos, 2u);
  EXPECT_LE(pc.counters().hellos, 4u);

  auto m = [](std::uint64_t seq, std::int64_t rtt) {
    qb::MeasurementFrame f = measurement(7, seq);
    f.last_rtt_ns = rtt;
    return qb::encode(f);
  };
  Bytes corrupt = m(4, -1);
  corrupt[50] ^= 0x10;
  const Bytes garbage = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
  const Bytes oversize(3000, 0x51);
  rig.reply(m(1, 100'000));                               // accepted
  rig.reply(m(1, 100'000));                               // duplicate
  rig.reply(m(3, 200'000));                               // accepted (2 lost: fine)
  rig.reply(m(2, 150'000));                               // out of order
  rig.reply(qb::encode(measurement(8, 5)));               // wrong rig
  rig.reply(corrupt);                                     // CRC
  rig.reply(garbage);                                     // malformed (too short)
  rig.reply(qb::encode(command(7, 4, 0)));                // malformed: a PC never gets COMMAND
  rig.reply(oversize);                                    // malformed (BadMagic/oversize)
  rig.reply(m(4, 300'000));                               // accepted

  std::vector<std::uint64_t> got;
  while (auto f = pc.wait_measurement(200ms)) {
    EXPECT_TRUE(same_content(*f, measurement(7, f->seq)));
    got.push_back(f->seq);
  }
  EXPECT_EQ(got, (std::vector<std::uint64_t>{1, 3, 4}));
  const qb::LinkCounters& c = pc.counters();
  EXPECT_EQ(c.received, 10u);
  EXPECT_EQ(c.accepted, 3u);
  EXPECT_EQ(c.duplicate, 1u);
  EXPECT_EQ(c.out_of_order, 1u);
  EXPECT_EQ(c.wrong_rig, 1u);
  EXPECT_EQ(c.crc_failed, 1u);
  EXPECT_EQ(c.malformed, 3u);
  EXPECT_EQ(c.stale, 0u);
  EXPECT_EQ(c.rejected(), 7u);

  const qb::PcLink::Timing t = pc.timing();
  EXPECT_EQ(t.samples, 3u);
  EXPECT_EQ(t.rtt_samples, 3u);
  EXPECT_EQ(t.rtt_p50_ns, 200'000);
  EXPECT_EQ(t.rtt_max_ns, 300'000);
  EXPECT_EQ(t.jitter_samples, 1u);  // only 3 -> 4 are consecutive
  EXPECT_GE(pc.fd(), 0);
}

// ------------------------------------------------------------ rig side -----

TEST(RigLink, LearnsThePeerFromAValidHelloOnly) {
  qb::RigLink rig("127.0.0.1:0", 7);
  Peer pc;
  EXPECT_FALSE(rig.wait_peer(10ms));
  pc.send_to(qb::encode(command(7, 1, 0)), rig.port());             // before any measurement
  pc.send_to(qb::encode(qb::HelloFrame{8, 1000}), rig.port());      // wrong rig
  EXPECT_FALSE(rig.wait_peer(50ms));
  EXPECT_FALSE(rig.has_peer());
  rig.send_measurement(measurement(7, 1));                          // no peer: no-op
  pc.send_to(qb::encode(qb::HelloFrame{7, 2000}), rig.port());
  EXPECT_TRUE(rig.wait_peer(1000ms));
  EXPECT_TRUE(rig.has_peer());
  EXPECT_EQ(rig.requested_period_us(), 2000u);
  const qb::LinkCounters& c = rig.counters();
  EXPECT_EQ(c.received, 3u);
  EXPECT_EQ(c.future, 1u);
  EXPECT_EQ(c.wrong_rig, 1u);
  EXPECT_EQ(c.hellos, 1u);
  EXPECT_EQ(c.accepted, 0u);
}

TEST(RigLink, SequenceRulesOnCommands) {
  qb::RigLink rig("127.0.0.1:0", 7);
  Peer pc;
  pc.send_to(qb::encode(qb::HelloFrame{7, 0}), rig.port());
  ASSERT_TRUE(rig.wait_peer(1000ms));

  // Period 5: the first measurement, answered once.
  rig.send_measurement(measurement(7, 5));
  Bytes b = pc.recv();
  qb::Decoded d = qb::decode(b.data(), b.size());
  ASSERT_EQ(d.error, qb::DecodeError::None);
  EXPECT_TRUE(same_content(d.measurement, measurement(7, 5)));
  EXPECT_EQ(d.measurement.last_rtt_ns, -1);
  EXPECT_EQ(d.measurement.rejected_commands, 0u);
  const std::int64_t t5 = d.measurement.rig_time_ns;
  pc.reply(qb::encode(command(7, 5, t5, 0.5)));
  auto c = rig.wait_command(5, Clock::now() + 2s);
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(c->ua, 0.5);
  EXPECT_GT(rig.last_rtt_ns(), 0);

  // Period 6: every kind of bad command first, then the good one.
  rig.send_measurement(measurement(7, 6));
  b = pc.recv();
  d = qb::decode(b.data(), b.size());
  EXPECT_EQ(d.measurement.last_rtt_ns, rig.last_rtt_ns());  // the round trip of command 5
  const std::int64_t t6 = d.measurement.rig_time_ns;
  Bytes bad_crc = qb::encode(command(7, 6, t6));
  bad_crc[45] ^= 0x01;
  pc.reply(qb::encode(command(7, 5, t5)));                       // duplicate
  pc.reply(qb::encode(command(7, 3, 3)));                        // out of order
  pc.reply(qb::encode(command(7, 7, t6)));                       // future
  pc.reply(qb::encode(command(9, 6, t6)));                       // wrong rig
  pc.reply(qb::encode(command(7, 6, t6 + 1)));                   // stale: echoes another measurement
  pc.reply(qb::encode(command(7, 6, t6, std::nan(""))));         // malformed: NaN command
  pc.reply(qb::encode(measurement(7, 6)));                       // malformed: a rig never gets MEASUREMENT
  pc.reply(bad_crc);                                             // CRC
  pc.reply(qb::encode(command(7, 6, t6, -0.25)));                // accepted
  c = rig.wait_command(6, Clock::now() + 2s);
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(c->ua, -0.25);
  EXPECT_EQ(c->seq, 6u);
  {
    const qb::LinkCounters& k = rig.counters();
    EXPECT_EQ(k.duplicate, 1u);
    EXPECT_EQ(k.out_of_order, 1u);
    EXPECT_EQ(k.future, 1u);
    EXPECT_EQ(k.wrong_rig, 1u);
    EXPECT_EQ(k.stale, 1u);
    EXPECT_EQ(k.malformed, 2u);
    EXPECT_EQ(k.crc_failed, 1u);
    EXPECT_EQ(k.accepted, 2u);
    EXPECT_EQ(k.rejected(), 8u);
  }

  // Periods 7 and 8 go out back to back; command 7 arrives while the rig is
  // in period 8: stale (newer than the last accepted, older than current).
  rig.send_measurement(measurement(7, 7));
  b = pc.recv();
  const std::int64_t t7 = qb::decode(b.data(), b.size()).measurement.rig_time_ns;
  rig.send_measurement(measurement(7, 8));
  b = pc.recv();
  d = qb::decode(b.data(), b.size());
  EXPECT_EQ(d.measurement.rejected_commands, 8u);
  EXPECT_EQ(d.measurement.last_rtt_ns, -1);  // command 7 has not arrived
  pc.reply(qb::encode(command(7, 7, t7)));
  pc.reply(qb::encode(command(7, 8, d.measurement.rig_time_ns, 0.75)));
  c = rig.wait_command(8, Clock::now() + 2s);
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(c->ua, 0.75);
  EXPECT_EQ(rig.counters().stale, 2u);

  // Period 9: no answer before the deadline.
  rig.send_measurement(measurement(7, 9));
  const auto t0 = Clock::now();
  EXPECT_FALSE(rig.wait_command(9, t0 + 30ms).has_value());
  EXPECT_GE(Clock::now() - t0, 30ms);

  // A new PC says HELLO: measurements go to it from now on.
  Peer pc2;
  pc2.send_to(qb::encode(qb::HelloFrame{7, 0}), rig.port());
  EXPECT_FALSE(rig.wait_command(10, Clock::now() + 50ms).has_value());
  rig.send_measurement(measurement(7, 10));
  b = pc2.recv();
  d = qb::decode(b.data(), b.size());
  ASSERT_EQ(d.error, qb::DecodeError::None);
  EXPECT_EQ(d.measurement.seq, 10u);
  EXPECT_EQ(rig.counters().hellos, 2u);
}

// ------------------------------------------------- loop through the relay ---

namespace {

constexpr int kTail = 2;

struct LoopOptions {
  qb::RelayFaults to_pc, to_rig;
  int periods = 300;
  std::chrono::milliseconds command_wait{1000};  // free-running: the rig waits this long per period
  std::chrono::milliseconds wait_after_timeout{0};  // >0: and this long in a period after a timeout
  std::chrono::milliseconds fixed_period{0};   // >0: a real-time rig with this period
  std::uint32_t watchdog_periods = 20;
  int blackout_from = -1, blackout_to = -1;    // periods [from, to) blacked out
};

struct LoopResult {
  qb::LinkCounters pc, rig;
  qb::FaultRelay::Counts to_pc{}, to_rig{};
  std::uint64_t rig_sent = 0, pc_commands = 0;
  std::vector<std::uint64_t> pc_seqs, rig_seqs;
  bool pc_content_ok = true, rig_content_ok = true;
  std::uint64_t trips = 0, recoveries = 0;
  bool tripped_at_end = false;
  int first_trip = -1;
  std::vector<bool> tripped;  // per period (index k-1)
  std::vector<bool> got;      // per period: a valid command arrived in time
  std::uint64_t pc_saw_tripped_flag = 0;
  bool last_flag_clear = false;
  qb::PcLink::Timing timing{};
};

LoopResult run_loop(const LoopOptions& o) {
  constexpr std::uint64_t kRig = 3;
  LoopResult r;
  qb::RigLink rig("127.0.0.1:0", kRig);
  qb::FaultRelay relay(0, "127.0.0.1:" + std::to_string(rig.port()), {}, {});
  qb::PcLink pc("127.0.0.1:" + std::to_string(relay.port()), kRig);
  std::atomic<bool> rig_done{false}, pc_done{false};

  std::thread pc_thread([&] {
    auto quiet_since = Clock::now();
    for (;;) {
      auto m = pc.wait_measurement(20ms);
      if (m) {
        quiet_since = Clock::now();
        if (!same_content(*m, measurement(kRig, m->seq))) r.pc_content_ok = false;
        if (m->flags & qb::kFlagWatchdogTripped) ++r.pc_saw_tripped_flag;
        r.last_flag_clear = !(m->flags & qb::kFlagWatchdogTripped);
        r.pc_seqs.push_back(m->seq);
        pc.send_command(answer(*m));
        ++r.pc_commands;
      } else if (rig_done && Clock::now() - quiet_since > 150ms) {
        break;
      }
    }
    pc_done = true;
  });

  qb::Watchdog wd(o.watchdog_periods);
  if (!rig.wait_peer(5000ms)) {
    rig_done = true;
    pc_thread.join();
    ADD_FAILURE() << "no HELLO reached the rig";
    return r;
  }
  auto deadline = Clock::now();
  bool timed_out = false;
  // kTail clean periods at the end release whatever the relay still holds
  // (a held datagram is sent after the next one), so every count is final.
  for (int k = 1; k <= o.periods + kTail; ++k) {
    if (k == o.periods + 1) relay.set_faults({}, {});
    if (k == o.blackout_from) relay.set_blackout(true);
    if (k == o.blackout_to) relay.set_blackout(false);
    qb::MeasurementFrame m = measurement(kRig, static_cast<std::uint64_t>(k));
    if (wd.tripped()) m.flags |= qb::kFlagWatchdogTripped;
    rig.send_measurement(m);
    ++r.rig_sent;
    const auto now = Clock::now();
    if (o.fixed_period.count() > 0) {
      // A real-time rig; after a stall of the test machine it starts afresh
      // instead of rushing through the missed periods.
      deadline += o.fixed_period;
      if (deadline < now + o.fixed_period / 2) deadline = now + o.fixed_period;
    } else if (k > o.periods) {
      deadline = now + 1000ms;
    } else if (timed_out && o.wait_after_timeout.count() > 0) {
      deadline = now + o.wait_after_timeout;
    } else {
      deadline = now + o.command_wait;
    }
    auto c = rig.wait_command(static_cast<std::uint64_t>(k), deadline);
    timed_out = !c;
    if (c) {
      if (*c != answer(m)) r.rig_content_ok = false;
      r.rig_seqs.push_back(c->seq);
    }
    if (k == 1) relay.set_faults(o.to_pc, o.to_rig);  // the link is up: faults on
    const bool was = wd.tripped();
    wd.update(c.has_value());
    if (!was && wd.tripped() && r.first_trip < 0) r.first_trip = k;
    r.tripped.push_back(wd.tripped());
    r.got.push_back(c.has_value());
    if (o.fixed_period.count() > 0) std::this_thread::sleep_until(deadline);
  }
  rig_done = true;
  // Keep reading until the PC has stopped: late commands and its HELLOs are
  // counted here, so the relay's and the rig's counts can be compared.
  const auto after = static_cast<std::uint64_t>(o.periods + kTail + 1);
  while (!pc_done) rig.wait_command(after, Clock::now() + 20ms);
  rig.wait_command(after, Clock::now() + 100ms);
  pc_thread.join();

  r.pc = pc.counters();
  r.rig = rig.counters();
  r.to_pc = relay.counts_to_pc();
  r.to_rig = relay.counts_to_rig();
  r.trips = wd.trips();
  r.recoveries = wd.recoveries();
  r.tripped_at_end = wd.tripped();
  r.timing = pc.timing();
  return r;
}

/// What holds whatever the faults and the machine's load.
void expect_conservation(const LoopResult& r) {
  // Loopback loses nothing: each side receives what the relay sent it.
  EXPECT_EQ(r.to_pc.send_failed + r.to_rig.send_failed, 0u);
  EXPECT_EQ(r.pc.received, r.to_pc.forwarded + r.to_pc.duplicated);
  EXPECT_EQ(r.rig.received, r.to_rig.forwarded + r.to_rig.duplicated);
  // The relay passed on or dropped every datagram it was given.
  EXPECT_EQ(r.rig_sent, r.to_pc.forwarded + r.to_pc.dropped);
  EXPECT_EQ(r.pc_commands + r.pc.hellos, r.to_rig.forwarded + r.to_rig.dropped);
  // Every datagram is accepted or counted under one reason.
  EXPECT_EQ(r.pc.received, r.pc.accepted + r.pc.rejected());
  EXPECT_EQ(r.rig.received, r.rig.accepted + r.rig.hellos + r.rig.rejected());
  EXPECT_EQ(r.pc.accepted, r.pc_seqs.size());
  EXPECT_EQ(r.rig.accepted, r.rig_seqs.size());
  // Nothing corrupted got through, and the order held.
  EXPECT_TRUE(r.pc_content_ok);
  EXPECT_TRUE(r.rig_content_ok);
  EXPECT_TRUE(std::is_sorted(r.pc_seqs.begin(), r.pc_seqs.end()) &&
              std::adjacent_find(r.pc_seqs.begin(), r.pc_seqs.end()) == r.pc_seqs.end());
  EXPECT_TRUE(std::is_sorted(r.rig_seqs.begin(), r.rig_seqs.end()) &&
              std::adjacent_find(r.rig_seqs.begin(), r.rig_seqs.end()) == r.rig_seqs.end());
  EXPECT_EQ(r.pc.send_failed + r.rig.send_failed, 0u);
}

qb::RelayFaults faults(double loss, double dup, double reorder, double corrupt, std::uint64_t seed) {
  return qb::RelayFaults{loss, dup, reorder, corrupt, seed};
}

}  // namespace

TEST(FaultLoop, CleanLinkAcceptsEveryPeriod) {
  LoopOptions o;
  o.periods = 200;
  const LoopResult r = run_loop(o);
  expect_conservation(r);
  EXPECT_EQ(r.pc.accepted, 200u + kTail);
  EXPECT_EQ(r.pc.rejected(), 0u);
  EXPECT_EQ(r.rig.accepted, 200u + kTail);
  EXPECT_EQ(r.rig.rejected(), 0u);
  EXPECT_EQ(r.trips, 0u);
  EXPECT_EQ(r.timing.rtt_samples, 199u + kTail);  // every measurement but the first reports one
  EXPECT_GT(r.timing.rtt_p50_ns, 0);
  EXPECT_LE(r.timing.rtt_p50_ns, r.timing.rtt_p99_ns);
  EXPECT_LE(r.timing.rtt_p99_ns, r.timing.rtt_max_ns);
}

TEST(FaultLoop, LossIsCountedOnBothSides) {
  LoopOptions o;
  o.to_pc = faults(0.1, 0, 0, 0, 11);
  o.to_rig = faults(0.1, 0, 0, 0, 12);
  o.command_wait = 20ms;
  const LoopResult r = run_loop(o);
  expect_conservation(r);
  EXPECT_GT(r.to_pc.dropped, 10u);
  EXPECT_GT(r.to_rig.dropped, 10u);
  EXPECT_EQ(r.pc.accepted, r.to_pc.forwarded);  // every measurement that got through
  EXPECT_EQ(r.pc.rejected(), 0u);
  EXPECT_EQ(r.rig.duplicate + r.rig.out_of_order + r.rig.crc_failed + r.rig.malformed, 0u);
  EXPECT_EQ(r.rig.accepted + r.rig.stale + r.rig.hellos, r.rig.received);
  EXPECT_LT(r.rig.accepted, 300u);
}

TEST(FaultLoop, DuplicatesAreCountedOnBothSides) {
  LoopOptions o;
  o.to_pc = faults(0, 0.1, 0, 0, 21);
  o.to_rig = faults(0, 0.1, 0, 0, 22);
  // (the default 1 s wait: no command is late, each copy is a duplicate, not stale)
  const LoopResult r = run_loop(o);
  expect_conservation(r);
  EXPECT_GT(r.to_pc.duplicated, 10u);
  EXPECT_GT(r.to_rig.duplicated, 10u);
  EXPECT_EQ(r.pc.duplicate, r.to_pc.duplicated);
  EXPECT_EQ(r.rig.duplicate, r.to_rig.duplicated);
  EXPECT_EQ(r.pc.accepted, 300u + kTail);
  EXPECT_EQ(r.rig.accepted, 300u + kTail);
  EXPECT_EQ(r.pc.rejected(), r.pc.duplicate);
  EXPECT_EQ(r.rig.rejected(), r.rig.duplicate);
}

// Reordering one direction at a time: a held datagram waits for the next one
// in its direction, and that next one only comes after the rig's wait for the
// held period ran out. With both directions holding at once the PC can go
// quiet for 100 ms and say HELLO, and the HELLO, not a command, would release
// a held command (which then is stale, not out of order).
TEST(FaultLoop, ReorderingTowardsThePcIsCounted) {
  LoopOptions o;
  o.periods = 150;
  o.to_pc = faults(0, 0, 0.1, 0, 31);
  o.command_wait = 40ms;  // each held measurement costs one wait
  const LoopResult r = run_loop(o);
  expect_conservation(r);
  EXPECT_GT(r.to_pc.reordered, 4u);
  // The held measurement k arrives after k+1: out of order at the PC.
  EXPECT_EQ(r.pc.out_of_order, r.to_pc.reordered);
  EXPECT_EQ(r.pc.rejected(), r.pc.out_of_order);
  EXPECT_EQ(r.pc.accepted, 150u + kTail - r.to_pc.reordered);
}

TEST(FaultLoop, ReorderingTowardsTheRigIsCounted) {
  LoopOptions o;
  o.periods = 150;
  o.to_rig = faults(0, 0, 0.1, 0, 32);
  o.command_wait = 40ms;  // each held command costs one wait
  // The command after a held one releases it; it must not be late itself
  // (then both would be stale), whatever the machine's load.
  o.wait_after_timeout = 1000ms;
  const LoopResult r = run_loop(o);
  expect_conservation(r);
  EXPECT_GT(r.to_rig.reordered, 4u);
  // The held command k arrives after k+1, which the rig accepted: out of order.
  EXPECT_EQ(r.rig.out_of_order, r.to_rig.reordered);
  EXPECT_EQ(r.rig.duplicate + r.rig.crc_failed + r.rig.malformed + r.rig.future, 0u);
  EXPECT_EQ(r.pc.rejected(), 0u);
}

TEST(FaultLoop, CorruptionIsCaughtOnBothSides) {
  LoopOptions o;
  o.to_pc = faults(0, 0, 0, 0.1, 41);
  o.to_rig = faults(0, 0, 0, 0.1, 42);
  o.command_wait = 20ms;
  const LoopResult r = run_loop(o);
  expect_conservation(r);
  EXPECT_GT(r.to_pc.corrupted, 10u);
  EXPECT_GT(r.to_rig.corrupted, 10u);
  EXPECT_EQ(r.pc.crc_failed + r.pc.malformed, r.to_pc.corrupted);
  EXPECT_EQ(r.rig.crc_failed + r.rig.malformed, r.to_rig.corrupted);
  EXPECT_GT(r.pc.crc_failed, r.pc.malformed);  // most bytes are behind the header checks
  EXPECT_EQ(r.pc.duplicate + r.pc.out_of_order + r.pc.wrong_rig, 0u);
}

TEST(FaultLoop, AllFaultsTogether) {
  LoopOptions o;
  o.periods = 400;
  o.to_pc = faults(0.05, 0.05, 0.05, 0.05, 51);
  o.to_rig = faults(0.05, 0.05, 0.05, 0.05, 52);
  o.command_wait = 20ms;
  const LoopResult r = run_loop(o);
  expect_conservation(r);
  for (const auto& [name, v] : {std::pair{"pc duplicate", r.pc.duplicate},
                                {"pc out_of_order", r.pc.out_of_order},
                                {"pc crc_failed", r.pc.crc_failed},
                                {"rig duplicate", r.rig.duplicate},
                                {"rig crc_failed", r.rig.crc_failed},
                                {"rig stale + out_of_order", r.rig.stale + r.rig.out_of_order}})
    EXPECT_GT(v, 0u) << name;
  // A corrupted datagram that is also duplicated arrives twice.
  EXPECT_GE(r.pc.crc_failed + r.pc.malformed, r.to_pc.corrupted);
  EXPECT_LE(r.pc.crc_failed + r.pc.malformed, 2 * r.to_pc.corrupted);
  EXPECT_GE(r.rig.crc_failed + r.rig.malformed, r.to_rig.corrupted);
  EXPECT_LE(r.rig.crc_failed + r.rig.malformed, 2 * r.to_rig.corrupted);
  EXPECT_GT(r.pc.accepted, 300u);
  EXPECT_LT(r.pc.accepted, 400u);
}

TEST(FaultLoop, WatchdogTripsInABlackoutAndRecoversAfterIt) {
  LoopOptions o;
  o.periods = 300;
  o.fixed_period = 5ms;
  o.watchdog_periods = 40;  // 200 ms without a valid command (a loaded machine can stall 100 ms)
  o.blackout_from = 100;
  o.blackout_to = 200;
  const LoopResult r = run_loop(o);
  expect_conservation(r);
  EXPECT_EQ(r.trips, 1u);
  EXPECT_EQ(r.recoveries, 1u);
  EXPECT_FALSE(r.tripped_at_end);
  // It trips on the 40th period after the last valid command: 139 when
  // command 99 made it in time (a late command on a loaded machine moves it).
  ASSERT_GT(r.first_trip, 0);
  int last_ok = r.first_trip - 1;
  while (last_ok > 0 && !r.got.at(last_ok - 1)) --last_ok;
  EXPECT_EQ(r.first_trip, last_ok + 40);
  EXPECT_GE(last_ok, 90);  // commands flowed up to the blackout
  EXPECT_LT(r.first_trip, 200);
  for (int k = 1; k < last_ok; ++k) EXPECT_FALSE(r.tripped.at(k - 1)) << "period " << k;
  EXPECT_TRUE(r.tripped.at(198));   // period 199: still dark
  EXPECT_FALSE(r.tripped.back());
  // The PC is told: the first measurement after the blackout carries the flag.
  EXPECT_GE(r.pc_saw_tripped_flag, 1u);
  EXPECT_TRUE(r.last_flag_clear);
  EXPECT_GE(r.to_pc.dropped, 100u);  // measurements 100..199
  // The PC said HELLO in the dark (measurements stopped for >100 ms).
  EXPECT_GE(r.pc.hellos, 2u);
}

// ------------------------------------------------------------ the relay ----

namespace {

struct RelayRun {
  qb::FaultRelay::Counts counts{};
  std::vector<int> copies;         // per datagram index: how many arrived
  std::vector<bool> corrupted;     // per index: arrived with a changed byte
  std::uint64_t arrived = 0;
};

/// Sends `n` numbered datagrams PC -> rig through a relay, in chunks, each
/// chunk only once the previous one is through (no socket buffer overflows
/// however loaded the machine is).
RelayRun relay_run(const qb::RelayFaults& to_rig, int n) {
  Peer rig, pc;
  qb::FaultRelay relay(0, "127.0.0.1:" + std::to_string(rig.port()), {}, to_rig);
  RelayRun r;
  r.copies.assign(n, 0);
  r.corrupted.assign(n, false);
  // The index three times (the middle one inverted): one flipped byte
  // leaves two that agree.
  auto datagram = [](std::uint64_t i) {
    Bytes b(24);
    for (int j = 0; j < 8; ++j) {
      b[j] = static_cast<std::uint8_t>(i >> (8 * j));
      b[8 + j] = static_cast<std::uint8_t>(~(i >> (8 * j)));
      b[16 + j] = b[j];
    }
    return b;
  };
  auto index_of = [](const Bytes& b) {
    std::uint64_t x = 0, y = 0, z = 0;
    for (int j = 7; j >= 0; --j) {
      x = (x << 8) | b[j];
      y = (y << 8) | static_cast<std::uint8_t>(~b[8 + j]);
      z = (z << 8) | b[16 + j];
    }
    return x == y || x == z ? x : y;
  };
  int sent = 0;
  while (sent < n) {
    for (int j = 0; j < 20 && sent < n; ++j) pc.send_to(datagram(sent++), relay.port());
    const auto give_up = Clock::now() + 5s;
    for (;;) {
      const auto c = relay.counts_to_rig();
      const bool relayed_all = c.forwarded + c.dropped == static_cast<std::uint64_t>(sent);
      if (relayed_all && r.arrived == c.forwarded + c.duplicated) break;
      if (Clock::now() > give_up) {
        ADD_FAILURE() << "relay stalled after " << sent << " datagrams";
        return r;
      }
      if (r.arrived == c.forwarded + c.duplicated) {  // nothing more on its way yet
        std::this_thread::sleep_for(1ms);
        continue;
      }
      const Bytes b = rig.recv();
      if (b.size() != 24) {
        ADD_FAILURE() << "datagram of " << b.size() << " bytes";
        return r;
      }
      ++r.arrived;
      const std::uint64_t idx = index_of(b);
      if (idx >= static_cast<std::uint64_t>(n)) {
        ADD_FAILURE() << "unknown datagram " << idx;
        return r;
      }
      ++r.copies[idx];
      if (b != datagram(idx)) r.corrupted[idx] = true;
    }
  }
  r.counts = relay.counts_to_rig();
  return r;
}

}  // namespace

TEST(FaultRelay, FaultsFollowTheirProbabilitiesAndAreCountedExactly) {
  const int n = 2000;
  const RelayRun r = relay_run(faults(0.1, 0.1, 0, 0.1, 7), n);
  int missing = 0, doubled = 0, corrupted = 0;
  for (int i = 0; i < n; ++i) {
    missing += r.copies[i] == 0;
    doubled += r.copies[i] == 2;
    corrupted += r.corrupted[i];
    EXPECT_LE(r.copies[i], 2) << i;
  }
  EXPECT_EQ(static_cast<std::uint64_t>(missing), r.counts.dropped);
  EXPECT_EQ(static_cast<std::uint64_t>(doubled), r.counts.duplicated);
  EXPECT_EQ(static_cast<std::uint64_t>(corrupted), r.counts.corrupted);
  EXPECT_EQ(r.counts.forwarded, static_cast<std::uint64_t>(n - missing));
  // Binomial(2000, 0.1): mean 200, sd 13.4; 5 sd either side.
  for (std::uint64_t v : {r.counts.dropped, r.counts.duplicated, r.counts.corrupted}) {
    EXPECT_GT(v, 133u);
    EXPECT_LT(v, 267u);
  }
}

TEST(FaultRelay, TheSameSeedLosesTheSameDatagrams) {
  const RelayRun a = relay_run(faults(0.2, 0, 0, 0, 99), 500);
  const RelayRun b = relay_run(faults(0.2, 0, 0, 0, 99), 500);
  const RelayRun c = relay_run(faults(0.2, 0, 0, 0, 100), 500);
  EXPECT_EQ(a.copies, b.copies);
  EXPECT_NE(a.copies, c.copies);
  EXPECT_GT(a.counts.dropped, 0u);
}

TEST(FaultRelay, BlackoutDropsEverything) {
  Peer rig, pc;
  qb::FaultRelay relay(0, "127.0.0.1:" + std::to_string(rig.port()), {}, {});
  relay.set_blackout(true);
  for (int i = 0; i < 10; ++i) pc.send_to(Bytes{1, 2, 3}, relay.port());
  const auto give_up = Clock::now() + 5s;
  while (relay.counts().dropped < 10 && Clock::now() < give_up) std::this_thread::sleep_for(1ms);
  EXPECT_EQ(relay.counts().dropped, 10u);
  relay.set_blackout(false);
  pc.send_to(Bytes{4, 5, 6}, relay.port());
  EXPECT_EQ(rig.recv(), (Bytes{4, 5, 6}));
  EXPECT_EQ(relay.counts().forwarded, 1u);
}
