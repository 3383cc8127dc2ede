// Real-time set-up of a process (realtime.h).
#include "qcar/cli/realtime.h"

#include <alloca.h>
#include <malloc.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <fmt/format.h>

#include "qcar/cli/cli.h"

namespace qcar::cli {
namespace {

constexpr int kCapIpcLock = 14;
constexpr int kCapSysNice = 23;

bool has_capability(int cap) {
  std::ifstream f("/proc/self/status");
  for (std::string l; std::getline(f, l);)
    if (l.rfind("CapEff:", 0) == 0) {
      const unsigned long long bits = std::stoull(l.substr(7), nullptr, 16);
      return (bits >> cap) & 1ULL;
    }
  return false;
}

std::string read_first_line(const std::string& path) {
  std::ifstream f(path);
  std::string l;
  std::getline(f, l);
  return l;
}

std::string limit_text(rlim_t v) { return v == RLIM_INFINITY ? std::string("unlimited") : std::to_string(v); }

std::string cpus_text(const cpu_set_t& set) {
  std::string s;
  for (int c = 0; c < CPU_SETSIZE; ++c)
    if (CPU_ISSET(c, &set)) {
      int e = c;
      while (e + 1 < CPU_SETSIZE && CPU_ISSET(e + 1, &set)) ++e;
      if (!s.empty()) s += ',';
      s += e == c ? fmt::format("{}", c) : fmt::format("{}-{}", c, e);
      c = e;
    }
  return s.empty() ? std::string("none") : s;
}

/// Every thread of this process (the skeleton applies the set-up before it
/// starts any, but a library may have started one in a static constructor).
std::vector<pid_t> threads() {
  std::vector<pid_t> t;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/proc/self/task", ec)) {
    try {
      t.push_back(static_cast<pid_t>(std::stol(e.path().filename().string())));
    } catch (const std::exception&) {
    }
  }
  if (t.empty()) t.push_back(0);
  return t;
}

}  // namespace

std::string policy_name(int policy) {
  switch (policy) {
    case SCHED_OTHER: return "SCHED_OTHER";
    case SCHED_FIFO: return "SCHED_FIFO";
    case SCHED_RR: return "SCHED_RR";
    case SCHED_BATCH: return "SCHED_BATCH";
    case SCHED_IDLE: return "SCHED_IDLE";
#ifdef SCHED_DEADLINE
    case SCHED_DEADLINE: return "SCHED_DEADLINE";
#endif
    default: return fmt::format("policy {}", policy);
  }
}

std::vector<int> parse_cpu_list(const std::string& list, const std::string& option) {
  auto bad = [&](const std::string& why) -> UsageError {
    return UsageError(fmt::format("{} '{}': {}", option, list, why));
  };
  if (list.empty()) throw bad("empty CPU list (expected e.g. 0, 0,2 or 1-3)");
  std::set<int> cpus;
  std::stringstream ss(list);
  for (std::string item; std::getline(ss, item, ',');) {
    if (item.empty()) throw bad("empty item (expected e.g. 0, 0,2 or 1-3)");
    auto number = [&](const std::string& s) {
      if (s.empty()) throw bad(fmt::format("'{}' lacks a CPU number (expected e.g. 0, 0,2 or 1-3)", item));
      if (!std::all_of(s.begin(), s.end(), [](unsigned char ch) { return std::isdigit(ch); }))
        throw bad(fmt::format("'{}' is not a CPU number (expected e.g. 0, 0,2 or 1-3)", s));
      const long v = std::stol(s.substr(0, 6));
      if (s.size() > 6 || v >= CPU_SETSIZE) throw bad(fmt::format("CPU {} is beyond {}", s, CPU_SETSIZE - 1));
      return static_cast<int>(v);
    };
    const auto dash = item.find('-');
    const int a = number(item.substr(0, dash));
    const int b = dash == std::string::npos ? a : number(item.substr(dash + 1));
    if (b < a) throw bad(fmt::format("range '{}' runs backwards", item));
    for (int c = a; c <= b; ++c) cpus.insert(c);
  }
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  if (sched_getaffinity(0, sizeof allowed, &allowed) != 0)
    throw bad(fmt::format("sched_getaffinity: {}", std::strerror(errno)));
  const long online = sysconf(_SC_NPROCESSORS_CONF);
  for (const int c : cpus)
    if (!CPU_ISSET(c, &allowed))
      throw bad(fmt::format("CPU {} is not available to this process (this machine has {} CPU(s); allowed: {})", c,
                            online, cpus_text(allowed)));
  return {cpus.begin(), cpus.end()};
}

std::string fifo_refusal_reason(int err, int priority) {
  std::string why = std::strerror(err);
  if (err == EPERM) {
    rlimit rl{};
    getrlimit(RLIMIT_RTPRIO, &rl);
    const bool root = geteuid() == 0, nice = has_capability(kCapSysNice);
    if (!root && !nice)
      why += fmt::format("; not root and no CAP_SYS_NICE (RLIMIT_RTPRIO is {}{}: run as root, grant CAP_SYS_NICE "
                         "(setcap cap_sys_nice+ep) or raise rtprio in /etc/security/limits.conf)",
                         limit_text(rl.rlim_cur),
                         rl.rlim_cur != RLIM_INFINITY && static_cast<long>(rl.rlim_cur) < priority
                             ? fmt::format(", below {}", priority)
                             : std::string());
    else if (!nice)
      why += "; root without CAP_SYS_NICE (a container without --cap-add SYS_NICE?)";
    const std::string runtime = read_first_line("/proc/sys/kernel/sched_rt_runtime_us");
    const std::string period = read_first_line("/proc/sys/kernel/sched_rt_period_us");
    if (runtime == "0")
      why += "; RT throttling leaves real-time tasks no time (/proc/sys/kernel/sched_rt_runtime_us is 0)";
    else if (!runtime.empty())
      why += fmt::format("; RT throttling: /proc/sys/kernel/sched_rt_runtime_us {} of sched_rt_period_us {}", runtime,
                         period);
    // cgroup v1 (cpu controller with RT group scheduling): a group with no
    // RT budget refuses SCHED_FIFO even to root.
    const std::string group = read_first_line("/sys/fs/cgroup/cpu/cpu.rt_runtime_us");
    if (group == "0") why += "; this cgroup's cpu.rt_runtime_us is 0 (no real-time budget for the group)";
  }
  return why;
}

void prefault_stack(std::size_t bytes) {
  // alloca: the pages below this frame, where the period's calls will run.
  auto* p = static_cast<volatile unsigned char*>(alloca(bytes));
  for (std::size_t i = 0; i < bytes; i += 4096) p[i] = 0;
}

void set_thread_fifo(int priority) {
  const int max = sched_get_priority_max(SCHED_FIFO), min = sched_get_priority_min(SCHED_FIFO);
  if (priority < min || priority > max)
    throw UsageError(fmt::format("--rt-priority {}: out of SCHED_FIFO's range {}..{}", priority, min, max));
  sched_param sp{};
  sp.sched_priority = priority;
  if (const int err = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp); err != 0) {
    throw UsageError(fmt::format("--rt-priority {}: pthread_setschedparam(SCHED_FIFO, {}) failed: {}", priority,
                                 priority, fifo_refusal_reason(err, priority)));
  }
}

std::string apply_realtime(const RealtimeRequest& r) {
  if (!r.any()) return {};
  std::string done;
  if (!r.cpus.empty()) {
    const auto cpus = parse_cpu_list(r.cpus);
    cpu_set_t set;
    CPU_ZERO(&set);
    for (const int c : cpus) CPU_SET(c, &set);
    for (const pid_t t : threads())
      if (sched_setaffinity(t, sizeof set, &set) != 0)
        throw UsageError(fmt::format("--cpus '{}': sched_setaffinity failed: {}", r.cpus, std::strerror(errno)));
    done = fmt::format("CPUs {}", cpus_text(set));
  }
  if (r.priority > 0) {
    const int max = sched_get_priority_max(SCHED_FIFO), min = sched_get_priority_min(SCHED_FIFO);
    if (r.priority < min || r.priority > max)
      throw UsageError(fmt::format("--rt-priority {}: out of SCHED_FIFO's range {}..{} (0: off)", r.priority, min, max));
    sched_param sp{};
    sp.sched_priority = r.priority;
    for (const pid_t t : threads())
      if (sched_setscheduler(t, SCHED_FIFO, &sp) != 0) {
        const int err = errno;
        throw UsageError(fmt::format("--rt-priority {}: sched_setscheduler(SCHED_FIFO, {}) failed: {}", r.priority,
                                     r.priority, fifo_refusal_reason(err, r.priority)));
      }
    if (sched_getscheduler(0) != SCHED_FIFO)
      throw UsageError(fmt::format("--rt-priority {}: the policy is {} after sched_setscheduler(SCHED_FIFO)",
                                   r.priority, policy_name(sched_getscheduler(0))));
    if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
      const int err = errno;
      rlimit rl{};
      getrlimit(RLIMIT_MEMLOCK, &rl);
      throw UsageError(fmt::format("--rt-priority {}: mlockall(MCL_CURRENT | MCL_FUTURE) failed: {} (RLIMIT_MEMLOCK "
                                   "{} bytes{}; run as root, grant CAP_IPC_LOCK or raise memlock in "
                                   "/etc/security/limits.conf)",
                                   r.priority, std::strerror(err), limit_text(rl.rlim_cur),
                                   has_capability(kCapIpcLock) ? "" : ", no CAP_IPC_LOCK"));
    }
    // Freed blocks stay in the process (no trim, no mmap'ed chunks): memory
    // reused by a later period is already faulted in and locked.
    mallopt(M_TRIM_THRESHOLD, -1);
    mallopt(M_MMAP_MAX, 0);
    prefault_stack();
    const std::string runtime = read_first_line("/proc/sys/kernel/sched_rt_runtime_us");
    done = fmt::format("SCHED_FIFO priority {}, memory locked{}{}", r.priority, done.empty() ? "" : ", ", done);
    if (!runtime.empty() && runtime != "-1")
      done += fmt::format(" (RT throttling on: real-time tasks get {} us of every {} us)", runtime,
                          read_first_line("/proc/sys/kernel/sched_rt_period_us"));
  }
  return "real-time: " + done;
}

}  // namespace qcar::cli
