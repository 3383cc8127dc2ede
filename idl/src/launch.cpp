// Child processes (see launch.h).
#include "qcar/idl/launch.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <thread>

#include "qcar/idl/dds.h"

extern char** environ;

namespace qcar::idl {

std::string find_binary(const std::string& name, const std::string& fallback_dir) {
  namespace fs = std::filesystem;
  std::vector<std::string> tried;
  std::error_code ec;
  const auto self = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) tried.push_back((self.parent_path() / name).string());
  if (const char* env = std::getenv("QCAR_BIN_DIR"); env && *env) tried.push_back(std::string(env) + "/" + name);
  if (!fallback_dir.empty()) tried.push_back(fallback_dir + "/" + name);
  for (const auto& p : tried)
    if (access(p.c_str(), X_OK) == 0) return p;
  std::string msg = "find_binary(): no executable '" + name + "'; tried:";
  for (const auto& p : tried) msg += " " + p;
  throw DdsError(msg);
}

Process::Process(const std::string& path, const std::vector<std::string>& args, const std::string& log_path)
    : name_(std::filesystem::path(path).filename().string()) {
  std::vector<std::string> store;
  store.push_back(path);
  store.insert(store.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& s : store) argv.push_back(s.data());
  argv.push_back(nullptr);

  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  if (!log_path.empty()) {
    posix_spawn_file_actions_addopen(&fa, 1, log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
  }
  // Children start with default signal dispositions and an empty mask.
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  sigset_t none, all;
  sigemptyset(&none);
  sigfillset(&all);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setsigdefault(&attr, &all);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
  const int rc = posix_spawn(&pid_, path.c_str(), &fa, &attr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  posix_spawnattr_destroy(&attr);
  if (rc != 0) {
    pid_ = -1;
    throw DdsError("Process: posix_spawn(" + path + ") failed: " + std::strerror(rc));
  }
}

Process::~Process() {
  if (pid_ > 0 && !code_) stop(std::chrono::milliseconds(2000));
}

Process::Process(Process&& o) noexcept : pid_(o.pid_), code_(o.code_), name_(std::move(o.name_)) { o.pid_ = -1; }

Process& Process::operator=(Process&& o) noexcept {
  if (this != &o) {
    if (pid_ > 0 && !code_) stop(std::chrono::milliseconds(2000));
    pid_ = o.pid_;
    code_ = o.code_;
    name_ = std::move(o.name_);
    o.pid_ = -1;
  }
  return *this;
}

bool Process::reap(bool block) {
  if (pid_ <= 0 || code_) return true;
  int st = 0;
  pid_t r;
  do {
    r = waitpid(pid_, &st, block ? 0 : WNOHANG);
  } while (r < 0 && errno == EINTR);
  if (r == pid_) {
    code_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    return true;
  }
  if (r < 0) {  // not our child any more (reaped elsewhere)
    code_ = -1;
    return true;
  }
  return false;
}

bool Process::running() { return pid_ > 0 && !reap(false); }

void Process::signal(int sig) {
  if (running()) ::kill(pid_, sig);
}

std::optional<int> Process::wait(std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (!reap(false)) {
    if (std::chrono::steady_clock::now() >= end) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return code_;
}

int Process::stop(std::chrono::milliseconds grace) {
  if (pid_ <= 0) return -1;
  signal(SIGTERM);
  if (auto c = wait(grace)) return *c;
  signal(SIGKILL);
  reap(true);
  return code_.value_or(-1);
}

}  // namespace qcar::idl
