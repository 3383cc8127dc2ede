// Internal: POSIX UDP helpers shared by PcLink, RigLink and FaultRelay.
#pragma once

#include <netinet/in.h>
#include <sys/socket.h>

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <string>

namespace qcar::bridge::detail {

/// "HOST:PORT" -> IPv4 address (HOST: dotted quad or a name resolved with
/// getaddrinfo). Throws std::runtime_error naming `what` and the text.
sockaddr_in resolve(const std::string& host_port, const std::string& what, bool allow_port0);

/// A non-blocking UDP socket bound to `addr`. Throws naming `what`.
int open_udp(const sockaddr_in& addr, const std::string& what);

std::uint16_t local_port(int fd);
std::string to_string(const sockaddr_in& a);
bool same(const sockaddr_in& a, const sockaddr_in& b);

/// Waits until fd is readable or `timeout` passes (poll, EINTR retried).
bool wait_readable(int fd, std::chrono::nanoseconds timeout);

/// One datagram, non-blocking. Returns its true length (may exceed cap: the
/// datagram was truncated), or -1 when nothing is queued. Errors caused by
/// ICMP (ECONNREFUSED and friends) are swallowed as "nothing queued".
long recv_datagram(int fd, std::uint8_t* buf, std::size_t cap, sockaddr_in* from);

/// Returns false on a send error (counted by the caller, never thrown: a
/// real-time link must go on).
bool send_datagram(int fd, const std::uint8_t* data, std::size_t n, const sockaddr_in& to);

/// Receive buffer size: larger than any frame, so an oversize datagram is
/// seen as one and refused as BadLength.
inline constexpr std::size_t kRecvBuffer = 2048;

}  // namespace qcar::bridge::detail
