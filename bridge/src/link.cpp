// PcLink and RigLink: the two ends of the rig link over UDP
// (docs/rig-link.md, "Sequence rules", "Timing", "Watchdog").
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>

#include "qcar/bridge/rig_link.h"
#include "udp.h"

namespace qcar::bridge {

using Clock = std::chrono::steady_clock;
using std::chrono::nanoseconds;

namespace {

constexpr auto kHelloInterval = std::chrono::milliseconds(100);

std::int64_t ns(Clock::duration d) {
  return std::chrono::duration_cast<nanoseconds>(d).count();
}

/// Nearest-rank percentile of `v` (p in [0, 1]); reorders v.
double percentile(std::vector<double>& v, double p) {
  if (v.empty()) return 0;
  std::size_t rank = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size())));
  if (rank == 0) rank = 1;
  auto it = v.begin() + static_cast<std::ptrdiff_t>(rank - 1);
  std::nth_element(v.begin(), it, v.end());
  return *it;
}

/// Counts a decode failure; true when the frame is good.
bool count_decode(LinkCounters& c, DecodeError e) {
  switch (e) {
    case DecodeError::None: return true;
    case DecodeError::BadCrc: ++c.crc_failed; return false;
    default: ++c.malformed; return false;
  }
}

bool finite_command(const CommandFrame& c) {
  if (!std::isfinite(c.ua)) return false;
  if (c.road_valid &&
      !(std::isfinite(c.road_t) && std::isfinite(c.road_xr) && std::isfinite(c.road_vr)))
    return false;
  return true;
}

}  // namespace

// ================================================================= PcLink ===

struct PcLink::Impl {
  int fd = -1;
  sockaddr_in rig_addr{};
  std::string rig_text;
  std::uint64_t rig = 0;
  std::uint32_t period_us = 0;
  LinkCounters counters;
  SequenceFilter filter;
  std::optional<Clock::time_point> last_accept, last_hello;
  std::uint64_t last_seq = 0;
  std::vector<double> rtt_ns, interarrival_ns;
  std::uint8_t buf[detail::kRecvBuffer];

  void maybe_hello(Clock::time_point now) {
    const bool quiet = !last_accept || now - *last_accept >= kHelloInterval;
    const bool due = !last_hello || now - *last_hello >= kHelloInterval;
    if (quiet && due) send_hello(now);
  }
  void send_hello(Clock::time_point now) {
    std::uint8_t f[kHelloFrameSize];
    encode_into(HelloFrame{rig, period_us}, f);
    if (detail::send_datagram(fd, f, sizeof f, rig_addr))
      ++counters.hellos;
    else
      ++counters.send_failed;
    last_hello = now;
  }
  /// When the next HELLO falls due (only while the link is quiet).
  std::optional<Clock::time_point> next_hello(Clock::time_point now) const {
    const Clock::time_point quiet_at = last_accept ? *last_accept + kHelloInterval : now;
    const Clock::time_point due_at = last_hello ? *last_hello + kHelloInterval : now;
    return std::max(quiet_at, due_at);
  }

  std::optional<MeasurementFrame> take(long n) {
    ++counters.received;
    if (n > static_cast<long>(sizeof buf)) {
      ++counters.malformed;  // oversize: not a version-1 frame
      return std::nullopt;
    }
    const Decoded d = decode(buf, static_cast<std::size_t>(n));
    if (!count_decode(counters, d.error)) return std::nullopt;
    if (d.type != FrameType::Measurement) {
      ++counters.malformed;  // a PC never receives COMMAND or HELLO
      return std::nullopt;
    }
    const MeasurementFrame& m = d.measurement;
    if (m.rig != rig) {
      ++counters.wrong_rig;
      return std::nullopt;
    }
    switch (filter.take(m.seq)) {
      case SeqVerdict::Duplicate: ++counters.duplicate; return std::nullopt;
      case SeqVerdict::OutOfOrder: ++counters.out_of_order; return std::nullopt;
      case SeqVerdict::Accept: break;
    }
    const auto now = Clock::now();
    if (last_accept && counters.accepted > 0 && m.seq == last_seq + 1)
      interarrival_ns.push_back(static_cast<double>(ns(now - *last_accept)));
    if (m.last_rtt_ns >= 0) rtt_ns.push_back(static_cast<double>(m.last_rtt_ns));
    ++counters.accepted;
    last_accept = now;
    last_seq = m.seq;
    return m;
  }
};

PcLink::PcLink(const std::string& rig_host_port, std::uint64_t rig, std::uint32_t period_us)
    : impl_(std::make_unique<Impl>()) {
  impl_->rig_addr = detail::resolve(rig_host_port, "rig link: rig address", false);
  impl_->rig_text = rig_host_port;
  impl_->rig = rig;
  impl_->period_us = period_us;
  sockaddr_in any{};
  any.sin_family = AF_INET;
  any.sin_addr.s_addr = htonl(INADDR_ANY);
  impl_->fd = detail::open_udp(any, "rig link to " + rig_host_port);
  impl_->rtt_ns.reserve(1 << 16);
  impl_->interarrival_ns.reserve(1 << 16);
}

PcLink::~PcLink() {
  if (impl_ && impl_->fd >= 0) ::close(impl_->fd);
}

std::optional<MeasurementFrame> PcLink::wait_measurement(std::chrono::microseconds timeout) {
  Impl& s = *impl_;
  const auto deadline = Clock::now() + timeout;
  for (;;) {
    auto now = Clock::now();
    s.maybe_hello(now);
    for (long n; (n = detail::recv_datagram(s.fd, s.buf, sizeof s.buf, nullptr)) >= 0;)
      if (auto m = s.take(n)) return m;
    now = Clock::now();
    if (now >= deadline) return std::nullopt;
    auto wake = deadline;
    if (auto h = s.next_hello(now)) wake = std::min(wake, std::max(*h, now));
    detail::wait_readable(s.fd, wake - now);
  }
}

void PcLink::send_command(const CommandFrame& c) {
  std::uint8_t f[kCommandFrameSize];
  encode_into(c, f);
  if (!detail::send_datagram(impl_->fd, f, sizeof f, impl_->rig_addr)) ++impl_->counters.send_failed;
}

void PcLink::send_hello() { impl_->send_hello(Clock::now()); }

const LinkCounters& PcLink::counters() const { return impl_->counters; }

PcLink::Timing PcLink::timing() const {
  Timing t{};
  t.samples = impl_->counters.accepted;
  std::vector<double> rtt = impl_->rtt_ns;
  t.rtt_samples = rtt.size();
  t.rtt_p50_ns = percentile(rtt, 0.50);
  t.rtt_p99_ns = percentile(rtt, 0.99);
  t.rtt_max_ns = rtt.empty() ? 0 : *std::max_element(rtt.begin(), rtt.end());

  // Jitter: how far each inter-arrival is from the median inter-arrival (the
  // rig's period as seen by the PC; no nominal period needed).
  std::vector<double> d = impl_->interarrival_ns;
  t.jitter_samples = d.size();
  const double median = percentile(d, 0.50);
  for (double& x : d) x = std::abs(x - median);
  t.jitter_p50_ns = percentile(d, 0.50);
  t.jitter_p99_ns = percentile(d, 0.99);
  t.jitter_max_ns = d.empty() ? 0 : *std::max_element(d.begin(), d.end());
  return t;
}

int PcLink::fd() const { return impl_->fd; }

// ================================================================ RigLink ===

struct RigLink::Impl {
  int fd = -1;
  std::uint64_t rig = 0;
  std::optional<sockaddr_in> peer;
  std::uint32_t requested_period_us = 0;
  LinkCounters counters;
  SequenceFilter filter;  // over accepted commands
  struct Sent {
    std::uint64_t seq;
    std::int64_t rig_time_ns;
    Clock::time_point at;
  };
  std::optional<Sent> last_sent;
  std::optional<std::uint64_t> rtt_seq;  // the command last_rtt_ns belongs to
  std::int64_t last_rtt_ns = -1;
  std::uint8_t buf[detail::kRecvBuffer];

  /// One datagram; `current`: the period whose command the rig waits for.
  std::optional<CommandFrame> take(long n, const sockaddr_in& from,
                                   std::optional<std::uint64_t> current) {
    const auto now = Clock::now();
    ++counters.received;
    if (n > static_cast<long>(sizeof buf)) {
      ++counters.malformed;
      return std::nullopt;
    }
    const Decoded d = decode(buf, static_cast<std::size_t>(n));
    if (!count_decode(counters, d.error)) return std::nullopt;
    if (d.type == FrameType::Hello) {
      if (d.hello.rig != rig) {
        ++counters.wrong_rig;
        return std::nullopt;
      }
      ++counters.hellos;
      peer = from;
      requested_period_us = d.hello.period_us;
      return std::nullopt;
    }
    if (d.type != FrameType::Command) {
      ++counters.malformed;  // a rig never receives MEASUREMENT
      return std::nullopt;
    }
    const CommandFrame& c = d.command;
    if (c.rig != rig) {
      ++counters.wrong_rig;
      return std::nullopt;
    }
    if (!finite_command(c)) {
      ++counters.malformed;  // NaN/Inf never reaches a valve
      return std::nullopt;
    }
    switch (filter.check(c.seq)) {
      case SeqVerdict::Duplicate: ++counters.duplicate; return std::nullopt;
      case SeqVerdict::OutOfOrder: ++counters.out_of_order; return std::nullopt;
      case SeqVerdict::Accept: break;
    }
    if (!current || c.seq > *current) {
      ++counters.future;
      return std::nullopt;
    }
    if (c.seq < *current) {
      ++counters.stale;
      return std::nullopt;
    }
    const bool sent_this = last_sent && last_sent->seq == c.seq;
    if (sent_this && c.rig_time_ns != last_sent->rig_time_ns) {
      ++counters.stale;  // answers another measurement with this seq (an earlier run)
      return std::nullopt;
    }
    filter.take(c.seq);
    ++counters.accepted;
    peer = from;
    if (sent_this) {
      last_rtt_ns = ns(now - last_sent->at);
      rtt_seq = c.seq;
    }
    return c;
  }
};

RigLink::RigLink(const std::string& bind_host_port, std::uint64_t rig)
    : impl_(std::make_unique<Impl>()) {
  const sockaddr_in a = detail::resolve(bind_host_port, "rig link: bind address", true);
  impl_->fd = detail::open_udp(a, "rig link at " + bind_host_port);
  impl_->rig = rig;
}

RigLink::~RigLink() {
  if (impl_ && impl_->fd >= 0) ::close(impl_->fd);
}

std::uint16_t RigLink::port() const { return detail::local_port(impl_->fd); }
bool RigLink::has_peer() const { return impl_->peer.has_value(); }
std::uint32_t RigLink::requested_period_us() const { return impl_->requested_period_us; }

bool RigLink::wait_peer(std::chrono::milliseconds timeout) {
  Impl& s = *impl_;
  const auto deadline = Clock::now() + timeout;
  for (;;) {
    sockaddr_in from{};
    // Nothing has been sent without a peer: every command here is "future".
    for (long n; !s.peer && (n = detail::recv_datagram(s.fd, s.buf, sizeof s.buf, &from)) >= 0;)
      s.take(n, from, std::nullopt);
    if (s.peer) return true;
    const auto now = Clock::now();
    if (now >= deadline) return false;
    detail::wait_readable(s.fd, deadline - now);
  }
}

void RigLink::send_measurement(const MeasurementFrame& m) {
  Impl& s = *impl_;
  if (!s.peer) return;
  MeasurementFrame out = m;
  if (out.last_rtt_ns == -1 && s.rtt_seq && m.seq > 0 && *s.rtt_seq == m.seq - 1)
    out.last_rtt_ns = s.last_rtt_ns;
  if (out.rejected_commands == 0) out.rejected_commands = s.counters.rejected();
  std::uint8_t f[kMeasurementFrameSize];
  encode_into(out, f);
  const auto at = Clock::now();
  if (!detail::send_datagram(s.fd, f, sizeof f, *s.peer)) ++s.counters.send_failed;
  s.last_sent = Impl::Sent{m.seq, m.rig_time_ns, at};
}

std::optional<CommandFrame> RigLink::wait_command(std::uint64_t seq, Clock::time_point deadline) {
  Impl& s = *impl_;
  for (;;) {
    sockaddr_in from{};
    for (long n; (n = detail::recv_datagram(s.fd, s.buf, sizeof s.buf, &from)) >= 0;)
      if (auto c = s.take(n, from, seq)) return c;
    const auto now = Clock::now();
    if (now >= deadline) return std::nullopt;
    detail::wait_readable(s.fd, deadline - now);
  }
}

const LinkCounters& RigLink::counters() const { return impl_->counters; }
std::int64_t RigLink::last_rtt_ns() const { return impl_->last_rtt_ns; }
int RigLink::fd() const { return impl_->fd; }

}  // namespace qcar::bridge
