#pragma once
// Real-time set-up of a process (--rt-priority N, --cpus LIST; docs/realtime.md):
// SCHED_FIFO at priority N, CPU affinity, memory locked and pre-faulted.
//
// Applied by the node skeleton (qcar/idl/node.h) before the body runs, so
// before Fast DDS creates any thread: every thread created afterwards
// (Fast DDS's receive, event and discovery threads among them) inherits the
// policy, the priority and the affinity. A process that cannot get what it
// asked throws UsageError naming what failed (exit 2): it never runs
// silently without it.
#include <cstddef>
#include <string>
#include <vector>

namespace qcar::cli {

/// What --rt-priority and --cpus asked for.
struct RealtimeRequest {
  int priority = 0;  ///< SCHED_FIFO priority 1..99; 0: the default policy (SCHED_OTHER), no memory lock
  std::string cpus;  ///< affinity "0", "0,2", "1-3"; empty: unchanged
  bool any() const { return priority > 0 || !cpus.empty(); }
};

/// The CPUs of a list such as "0", "0,2" or "0-1,3", sorted, each once.
/// Throws UsageError naming `option` and the list: bad syntax, a CPU this
/// process may not run on (not online or outside its cgroup's cpuset).
std::vector<int> parse_cpu_list(const std::string& list, const std::string& option = "--cpus");

/// Applies the request to every thread of the calling process (and, through
/// inheritance, to every thread it creates later): affinity, then
/// mlockall(MCL_CURRENT | MCL_FUTURE), malloc kept from returning memory to
/// the kernel (so a freed and reused block is not faulted in again), the
/// stack pre-faulted, then SCHED_FIFO. Nothing when !r.any(). Throws
/// UsageError naming the call that failed and why (EPERM: not root and no
/// CAP_SYS_NICE, RLIMIT_RTPRIO; RT throttling from
/// /proc/sys/kernel/sched_rt_runtime_us; RLIMIT_MEMLOCK). Returns one line
/// saying what was applied (empty when nothing was asked).
std::string apply_realtime(const RealtimeRequest& r);

/// Makes the calling thread SCHED_FIFO at `priority` (> 0), e.g. a
/// measurement thread of a process that is not itself real time. Throws as
/// apply_realtime does.
void set_thread_fifo(int priority);

/// Touches `bytes` of the calling thread's stack so that the period's calls
/// never take a page fault on it.
void prefault_stack(std::size_t bytes = 256 * 1024);

/// Why SCHED_FIFO may be refused here (root / CAP_SYS_NICE, RLIMIT_RTPRIO,
/// RT throttling): the text of the error for `err` (an errno).
std::string fifo_refusal_reason(int err, int priority);

/// The policy of a task as /proc/PID[/task/TID]/stat's field 41 gives it
/// ("SCHED_OTHER", "SCHED_FIFO", ...); for tests and diagnostics.
std::string policy_name(int policy);

}  // namespace qcar::cli
