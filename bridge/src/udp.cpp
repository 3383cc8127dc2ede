#include "udp.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace qcar::bridge::detail {

sockaddr_in resolve(const std::string& host_port, const std::string& what, bool allow_port0) {
  const auto fail = [&](const std::string& why) {
    throw std::runtime_error(what + " '" + host_port + "': " + why);
  };
  const auto colon = host_port.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == host_port.size())
    fail("expected HOST:PORT");
  const std::string host = host_port.substr(0, colon);
  const std::string port_text = host_port.substr(colon + 1);
  unsigned long port = 0;
  for (char ch : port_text) {
    if (ch < '0' || ch > '9') fail("port '" + port_text + "' is not a number");
    port = port * 10 + static_cast<unsigned long>(ch - '0');
    if (port > 65535) fail("port '" + port_text + "' is out of range 0..65535");
  }
  if (port == 0 && !allow_port0) fail("port 0 is not a peer's port");

  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  if (inet_pton(AF_INET, host.c_str(), &a.sin_addr) == 1) return a;

  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* res = nullptr;
  const int rc = getaddrinfo(host.c_str(), nullptr, &hints, &res);
  if (rc != 0 || res == nullptr) fail("cannot resolve host '" + host + "': " + gai_strerror(rc));
  a.sin_addr = reinterpret_cast<const sockaddr_in*>(res->ai_addr)->sin_addr;
  freeaddrinfo(res);
  return a;
}

int open_udp(const sockaddr_in& addr, const std::string& what) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) throw std::runtime_error(what + ": socket(): " + std::strerror(errno));
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    const int e = errno;
    ::close(fd);
    throw std::runtime_error(what + ": cannot bind " + to_string(addr) + ": " + std::strerror(e));
  }
  // Room for a few hundred frames when the reader is descheduled.
  const int buf = 1 << 20;
  ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &buf, sizeof buf);
  return fd;
}

std::uint16_t local_port(int fd) {
  sockaddr_in a{};
  socklen_t len = sizeof a;
  if (::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0) return 0;
  return ntohs(a.sin_port);
}

std::string to_string(const sockaddr_in& a) {
  char buf[INET_ADDRSTRLEN] = {};
  ::inet_ntop(AF_INET, &a.sin_addr, buf, sizeof buf);
  return std::string(buf) + ":" + std::to_string(ntohs(a.sin_port));
}

bool same(const sockaddr_in& a, const sockaddr_in& b) {
  return a.sin_addr.s_addr == b.sin_addr.s_addr && a.sin_port == b.sin_port;
}

bool wait_readable(int fd, std::chrono::nanoseconds timeout) {
  using namespace std::chrono;
  const auto deadline = steady_clock::now() + timeout;
  for (;;) {
    // ppoll: nanosecond timeout (poll's milliseconds would overshoot a 1 ms
    // period's deadline by up to a period).
    const auto left = std::max(nanoseconds::zero(), deadline - steady_clock::now());
    const auto s = duration_cast<seconds>(left);
    timespec ts{static_cast<time_t>(s.count()), static_cast<long>((left - s).count())};
    pollfd p{fd, POLLIN, 0};
    const int rc = ::ppoll(&p, 1, &ts, nullptr);
    if (rc > 0) return true;
    if (rc == 0) return false;
    if (errno != EINTR) return false;
  }
}

long recv_datagram(int fd, std::uint8_t* buf, std::size_t cap, sockaddr_in* from) {
  for (;;) {
    sockaddr_in src{};
    socklen_t len = sizeof src;
    const ssize_t n = ::recvfrom(fd, buf, cap, MSG_TRUNC, reinterpret_cast<sockaddr*>(&src), &len);
    if (n >= 0) {
      if (from) *from = src;
      return static_cast<long>(n);
    }
    // ECONNREFUSED & co report an ICMP error of an earlier send (the peer
    // was not up yet); the error is cleared by reporting it, datagrams queued
    // behind it are still there.
    if (errno == EINTR || errno == ECONNREFUSED || errno == EHOSTUNREACH ||
        errno == ENETUNREACH || errno == EHOSTDOWN)
      continue;
    return -1;  // EAGAIN: nothing queued
  }
}

bool send_datagram(int fd, const std::uint8_t* data, std::size_t n, const sockaddr_in& to) {
  for (;;) {
    const ssize_t rc =
        ::sendto(fd, data, n, 0, reinterpret_cast<const sockaddr*>(&to), sizeof to);
    if (rc == static_cast<ssize_t>(n)) return true;
    if (rc < 0 && errno == EINTR) continue;
    return false;
  }
}

}  // namespace qcar::bridge::detail
