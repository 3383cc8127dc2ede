// FaultRelay: a user-space UDP relay between a PC and a rig that loses,
// duplicates, reorders and corrupts datagrams on purpose (tests, fault
// injection). Deterministic for a given seed and datagram sequence: every
// datagram draws the same six random numbers whatever the probabilities.
#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <mutex>
#include <optional>
#include <random>
#include <stdexcept>
#include <thread>

#include "qcar/bridge/rig_link.h"
#include "udp.h"

namespace qcar::bridge {

using Clock = std::chrono::steady_clock;

namespace {

/// A datagram held for reordering is sent on its own after this long without
/// a next one, so nothing stays stuck in the relay.
constexpr auto kHoldLimit = std::chrono::milliseconds(250);

struct Direction {
  RelayFaults faults;
  std::mt19937_64 rng{1};
  FaultRelay::Counts counts{};
  std::vector<std::uint8_t> held;
  int held_copies = 0;
  Clock::time_point held_at{};
  bool holding = false;

  void configure(const RelayFaults& f) {
    faults = f;
    rng.seed(f.seed);
  }
  double uniform() { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }
};

}  // namespace

struct FaultRelay::Impl {
  int listen_fd = -1, rig_fd = -1, stop_fd = -1;
  sockaddr_in rig_addr{};
  std::optional<sockaddr_in> pc_addr;
  mutable std::mutex mu;  // guards the directions and blackout
  Direction to_pc, to_rig;
  bool blackout = false;
  std::thread thread;

  void send(Direction& d, int fd, const sockaddr_in& to, const std::uint8_t* p, std::size_t n,
            int copies) {
    for (int i = 0; i < copies; ++i)
      if (!detail::send_datagram(fd, p, n, to)) ++d.counts.send_failed;
  }

  /// Applies the faults to one datagram (mu held).
  void relay(Direction& d, int fd, const std::optional<sockaddr_in>& to, std::uint8_t* p,
             std::size_t n) {
    if (blackout || !to) {
      ++d.counts.dropped;
      return;
    }
    const double u_loss = d.uniform(), u_corrupt = d.uniform(), u_dup = d.uniform(),
                 u_reorder = d.uniform();
    const std::uint64_t r_pos = d.rng(), r_mask = d.rng();
    if (u_loss < d.faults.loss) {
      ++d.counts.dropped;
      return;
    }
    if (u_corrupt < d.faults.corrupt && n > 0) {
      p[r_pos % n] ^= static_cast<std::uint8_t>(1 + r_mask % 255);  // never 0: a real change
      ++d.counts.corrupted;
    }
    const int copies = u_dup < d.faults.duplicate ? 2 : 1;
    if (copies == 2) ++d.counts.duplicated;
    if (d.holding) {
      send(d, fd, *to, p, n, copies);
      send(d, fd, *to, d.held.data(), d.held.size(), d.held_copies);
      d.counts.forwarded += 2;
      ++d.counts.reordered;
      d.holding = false;
      return;
    }
    if (u_reorder < d.faults.reorder) {
      d.held.assign(p, p + n);
      d.held_copies = copies;
      d.held_at = Clock::now();
      d.holding = true;
      return;
    }
    send(d, fd, *to, p, n, copies);
    ++d.counts.forwarded;
  }

  void flush_held(Direction& d, int fd, const std::optional<sockaddr_in>& to, bool force) {
    if (!d.holding) return;
    if (!force && Clock::now() - d.held_at < kHoldLimit) return;
    d.holding = false;
    if (blackout || !to) {
      ++d.counts.dropped;
      return;
    }
    send(d, fd, *to, d.held.data(), d.held.size(), d.held_copies);
    ++d.counts.forwarded;
  }

  void run() {
    std::uint8_t buf[detail::kRecvBuffer];
    pollfd fds[3] = {{listen_fd, POLLIN, 0}, {rig_fd, POLLIN, 0}, {stop_fd, POLLIN, 0}};
    for (;;) {
      const int rc = ::poll(fds, 3, 5);
      if (rc < 0 && errno != EINTR) break;
      if (fds[2].revents & POLLIN) break;
      sockaddr_in from{};
      for (long n; (n = detail::recv_datagram(listen_fd, buf, sizeof buf, &from)) >= 0;) {
        std::lock_guard lock(mu);
        pc_addr = from;  // the PC is whoever talks to the listening port (the latest)
        relay(to_rig, rig_fd, rig_addr, buf, std::min<std::size_t>(n, sizeof buf));
      }
      for (long n; (n = detail::recv_datagram(rig_fd, buf, sizeof buf, &from)) >= 0;) {
        std::lock_guard lock(mu);
        relay(to_pc, listen_fd, pc_addr, buf, std::min<std::size_t>(n, sizeof buf));
      }
      std::lock_guard lock(mu);
      flush_held(to_rig, rig_fd, rig_addr, false);
      flush_held(to_pc, listen_fd, pc_addr, false);
    }
  }
};

FaultRelay::FaultRelay(std::uint16_t listen_port, const std::string& rig_host_port,
                       RelayFaults to_pc, RelayFaults to_rig)
    : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.rig_addr = detail::resolve(rig_host_port, "fault relay: rig address", false);
  sockaddr_in listen{};
  listen.sin_family = AF_INET;
  listen.sin_addr.s_addr = htonl(INADDR_ANY);
  listen.sin_port = htons(listen_port);
  s.listen_fd = detail::open_udp(listen, "fault relay: listening port");
  sockaddr_in any{};
  any.sin_family = AF_INET;
  any.sin_addr.s_addr = htonl(INADDR_ANY);
  try {
    s.rig_fd = detail::open_udp(any, "fault relay: rig-side socket");
  } catch (...) {
    ::close(s.listen_fd);
    throw;
  }
  s.stop_fd = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (s.stop_fd < 0) {
    ::close(s.listen_fd);
    ::close(s.rig_fd);
    throw std::runtime_error(std::string("fault relay: eventfd(): ") + std::strerror(errno));
  }
  s.to_pc.configure(to_pc);
  s.to_rig.configure(to_rig);
  s.thread = std::thread([&s] { s.run(); });
}

FaultRelay::~FaultRelay() {
  Impl& s = *impl_;
  const std::uint64_t one = 1;
  [[maybe_unused]] const auto w = ::write(s.stop_fd, &one, sizeof one);
  if (s.thread.joinable()) s.thread.join();
  ::close(s.listen_fd);
  ::close(s.rig_fd);
  ::close(s.stop_fd);
}

std::uint16_t FaultRelay::port() const { return detail::local_port(impl_->listen_fd); }

void FaultRelay::set_faults(RelayFaults to_pc, RelayFaults to_rig) {
  std::lock_guard lock(impl_->mu);
  impl_->to_pc.configure(to_pc);
  impl_->to_rig.configure(to_rig);
}

void FaultRelay::set_blackout(bool on) {
  std::lock_guard lock(impl_->mu);
  impl_->blackout = on;
}

FaultRelay::Counts FaultRelay::counts() const {
  std::lock_guard lock(impl_->mu);
  const Counts& a = impl_->to_pc.counts;
  const Counts& b = impl_->to_rig.counts;
  return Counts{a.forwarded + b.forwarded,   a.dropped + b.dropped,
                a.duplicated + b.duplicated, a.reordered + b.reordered,
                a.corrupted + b.corrupted,   a.send_failed + b.send_failed};
}
FaultRelay::Counts FaultRelay::counts_to_pc() const {
  std::lock_guard lock(impl_->mu);
  return impl_->to_pc.counts;
}
FaultRelay::Counts FaultRelay::counts_to_rig() const {
  std::lock_guard lock(impl_->mu);
  return impl_->to_rig.counts;
}

}  // namespace qcar::bridge
