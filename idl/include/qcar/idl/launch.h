#pragma once
// Child processes of `qcar run`, `qcar latency` and the integration tests.
//
// A Process is spawned with posix_spawn (stdout/stderr to a log file or
// inherited), can be signalled, and is waited for with a timeout. Its
// destructor kills a child still running (SIGTERM, then SIGKILL), so no
// child outlives its owner on any exit path; the qcar binaries also set
// PR_SET_PDEATHSIG so they die if their launcher is SIGKILLed.
#include <sys/types.h>

#include <chrono>
#include <optional>
#include <string>
#include <vector>

namespace qcar::idl {

/// Directory of a qcar binary: next to the running executable, else
/// $QCAR_BIN_DIR, else `fallback_dir` (e.g. the build tree's bin/).
/// Throws DdsError naming the binary and the places tried.
std::string find_binary(const std::string& name, const std::string& fallback_dir = {});

class Process {
 public:
  Process() = default;
  /// Spawns `path` with `args` (argv[1..]); output to `log_path` if not empty.
  Process(const std::string& path, const std::vector<std::string>& args, const std::string& log_path = {});
  ~Process();
  Process(Process&& o) noexcept;
  Process& operator=(Process&& o) noexcept;
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;

  pid_t pid() const { return pid_; }
  bool running();                 ///< not yet reaped
  void signal(int sig);           ///< no-op once reaped
  /// Waits for the exit; the exit code (128 + signal for a signal death), or
  /// nullopt on timeout.
  std::optional<int> wait(std::chrono::milliseconds timeout);
  /// SIGTERM, wait `grace`, then SIGKILL; returns the exit code.
  int stop(std::chrono::milliseconds grace = std::chrono::milliseconds(3000));
  std::optional<int> exit_code() const { return code_; }
  const std::string& name() const { return name_; }

 private:
  bool reap(bool block);
  pid_t pid_ = -1;
  std::optional<int> code_;
  std::string name_;
};

}  // namespace qcar::idl
