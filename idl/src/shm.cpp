// Stale Fast DDS shared-memory files: see qcar/idl/shm.h for why.
#include "qcar/idl/shm.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <charconv>
#include <chrono>
#include <filesystem>
#include <system_error>

namespace qcar::idl::shm {

namespace fs = std::filesystem;

namespace {

// RTPS well-known ports (DDSI-RTPS 2.x, 9.6.1.1): PB + DG * domain + offset.
constexpr int kPortBase = 7400;
constexpr int kDomainGain = 250;

const std::string kPortPrefix = "fastrtps_port";
const std::string kSemPrefix = "sem.fastrtps_port";

/// The port number of a Fast DDS port file name ("fastrtps_port22410",
/// "fastrtps_port22410_el", "sem.fastrtps_port22410_mutex"), or -1.
int port_of(const std::string& name) {
  std::string_view v = name;
  if (v.starts_with(kSemPrefix)) v.remove_prefix(kSemPrefix.size());
  else if (v.starts_with(kPortPrefix)) v.remove_prefix(kPortPrefix.size());
  else return -1;
  int port = 0;
  auto [end, ec] = std::from_chars(v.data(), v.data() + v.size(), port);
  if (ec != std::errc{} || end == v.data()) return -1;
  std::string_view rest(end, static_cast<size_t>(v.data() + v.size() - end));
  if (!(rest.empty() || rest == "_el" || rest == "_sl" || rest == "_mutex")) return -1;
  return port;
}

bool in_domain(int port, int domain) {
  const int lo = kPortBase + kDomainGain * domain;
  return port >= lo && port < lo + kDomainGain;
}

/// A lock file nobody holds: flock() it exclusively without blocking.
bool lock_free(const fs::path& p) {
  const int fd = ::open(p.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;  // vanished or unreadable: not ours to judge
  const bool free = ::flock(fd, LOCK_EX | LOCK_NB) == 0;
  ::close(fd);  // also releases the lock just taken
  return free;
}

/// Files this young may belong to a participant being created (its lock file
/// exists a moment before it is locked): never judged dead.
constexpr auto kSettle = std::chrono::seconds(5);

bool young(const fs::path& p) {
  std::error_code ec;
  const auto t = fs::last_write_time(p, ec);
  return !ec && fs::file_time_type::clock::now() - t < kSettle;
}

bool is_lock_file(const std::string& name) {
  return name.ends_with("_el") || name.ends_with("_sl");
}

template <class F>
void for_each_file(F&& f) {
  std::error_code ec;
  for (fs::directory_iterator it(directory(), ec), end; !ec && it != end; it.increment(ec))
    f(it->path(), it->path().filename().string());
}

}  // namespace

const std::string& directory() {
  static const std::string dir = "/dev/shm";
  return dir;
}

bool domain_has_files(int domain) {
  bool any = false;
  for_each_file([&](const fs::path&, const std::string& name) {
    const int port = port_of(name);
    any = any || (port >= 0 && in_domain(port, domain));
  });
  return any;
}

bool domain_idle(int domain) {
  bool idle = true;
  for_each_file([&](const fs::path& p, const std::string& name) {
    const int port = port_of(name);
    if (!idle || port < 0 || !in_domain(port, domain)) return;
    if (young(p) || (is_lock_file(name) && !lock_free(p))) idle = false;
  });
  return idle;
}

std::vector<std::string> clear_domain(int domain) {
  std::vector<std::string> removed;
  if (!domain_idle(domain)) return removed;
  for_each_file([&](const fs::path& p, const std::string& name) {
    const int port = port_of(name);
    std::error_code ec;
    if (port >= 0 && in_domain(port, domain) && fs::remove(p, ec)) removed.push_back(name);
  });
  return removed;
}

std::vector<std::string> remove_dead_segments() {
  std::vector<std::string> removed;
  for_each_file([&](const fs::path& p, const std::string& name) {
    // "fastrtps_<hex>_el" (participant segment) and data-sharing pools
    // "fast_datasharing_<guid>_el"; port files are handled per domain.
    if (!name.ends_with("_el") || port_of(name) >= 0) return;
    if (!(name.starts_with("fastrtps_") || name.starts_with("fast_datasharing_"))) return;
    if (young(p) || !lock_free(p)) return;
    const fs::path segment = p.parent_path() / name.substr(0, name.size() - 3);
    std::error_code ec;
    if (fs::remove(segment, ec)) removed.push_back(segment.filename().string());
    if (fs::remove(p, ec)) removed.push_back(name);
  });
  return removed;
}

}  // namespace qcar::idl::shm
