// The worker and the local engine (engine.h).
#include <fcntl.h>
#include <poll.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <deque>
#include <map>
#include <set>
#include <thread>

#include <fmt/format.h>

#include "qcar/campaign/engine.h"
#include "qcar/campaign/runner.h"

namespace qcar::campaign {
namespace {

using Clock = std::chrono::steady_clock;

volatile std::sig_atomic_t g_stop = 0;
void on_stop(int) { g_stop = 1; }

const Job& find_job(const std::vector<Job>& jobs, const std::string& id) {
  for (const auto& j : jobs)
    if (j.id == id) return j;
  throw CampaignError(fmt::format("no job '{}' in this campaign", id));
}

struct Batch {
  std::vector<std::string> ids;
  int attempt = 1;
};

struct Worker {
  pid_t pid = -1;
  int fd = -1;
  Batch batch;
  std::string buf;
  std::set<std::string> started, counted;  ///< counted: its result is in the summary
  std::map<std::string, int> failed_status;
  bool busy = false;  ///< inside a job
  bool early_exit = false;  ///< exited before beginning a job
};

std::string join(const std::vector<std::string>& v, const char* sep) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : sep) + x;
  return s;
}

pid_t spawn_worker(const Campaign& c, const Batch& b, int max_attempts, int& fd_out) {
  int p[2];
  if (pipe2(p, O_CLOEXEC) != 0) throw std::runtime_error(fmt::format("pipe: {}", std::strerror(errno)));
  const std::string exe = self_executable();
  const std::vector<std::string> argv{exe, "campaign", "worker", c.file, "--out", c.out, "--ids", join(b.ids, ","),
                                      "--attempt", std::to_string(b.attempt), "--max-attempts",
                                      std::to_string(max_attempts), "--engine", "local"};
  const std::string err_log = c.out + "/logs/workers.log";
  std::vector<char*> args;  // built before fork: the child only calls async-signal-safe functions
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error(fmt::format("fork: {}", std::strerror(errno)));
  if (pid == 0) {
    prctl(PR_SET_PDEATHSIG, SIGKILL);  // a killed campaign takes its workers along
    dup2(p[1], 1);
    const int err = open(err_log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (err >= 0) dup2(err, 2);
    execv(args[0], args.data());
    _exit(127);
  }
  close(p[1]);
  fd_out = p[0];
  return pid;
}

std::string clock_text(double s) {
  if (!(s >= 0) || s > 1e7) return "?";
  const long t = static_cast<long>(s + 0.5);
  return fmt::format("{:02}:{:02}:{:02}", t / 3600, (t / 60) % 60, t % 60);
}

}  // namespace

void record_lost(const Campaign& c, const Job& j, int attempts, int status, const std::string& why,
                 const std::string& engine) {
  Outcome o;
  o.ok = false;
  o.exit_status = status;
  o.error = why;
  o.command = shell_join(job_command(c, j, self_executable()));
  write_result(c, j, result_json(c, j, o, 0.0, attempts, engine));
}

void run_worker(const Campaign& c, const std::vector<Job>& jobs, const std::vector<std::string>& ids, int attempt,
                int max_attempts, const std::string& engine) {
  make_folders(c);
  const std::string qcar = self_executable();
  // The protocol keeps the original stdout; whatever a job prints (a plugin
  // law, a library) goes to stderr, so it cannot be taken for a protocol line.
  std::fflush(stdout);
  const int proto_fd = dup(1);
  FILE* proto = proto_fd >= 0 ? fdopen(proto_fd, "w") : nullptr;
  if (!proto) throw std::runtime_error(fmt::format("worker: cannot duplicate stdout: {}", std::strerror(errno)));
  dup2(2, 1);
  const auto say = [&](const std::string& line) {
    std::fprintf(proto, "%s\n", line.c_str());
    std::fflush(proto);
  };
  for (const auto& id : ids) {
    const Job& j = find_job(jobs, id);
    if (read_result(c, id)) {  // another runner finished it meanwhile
      say("ok " + id);
      continue;
    }
    say("start " + id);
    const auto t0 = Clock::now();
    const Outcome o = execute_job(c, j, qcar);
    const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
    if (o.ok || attempt >= max_attempts) write_result(c, j, result_json(c, j, o, wall, attempt, engine));
    say(o.ok ? "ok " + id : fmt::format("fail {} {}", id, o.exit_status));
  }
  std::fclose(proto);
}

RunSummary run_local(const Campaign& c, const std::vector<Job>& jobs, const RunOptions& o) {
  make_folders(c);
  RunSummary s;
  s.total = jobs.size();
  const auto t0 = Clock::now();
  std::vector<std::string> pending;
  for (const auto& j : jobs) {
    if (auto r = read_result(c, j.id)) {
      ++s.skipped;
      (r->value("status", "") == "ok" ? s.ok : s.failed) += 1;
    } else {
      pending.push_back(j.id);
    }
  }
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  s.workers = o.jobs > 0 ? o.jobs : cores;
  s.workers = std::max(1, std::min<int>(s.workers, static_cast<int>(std::max<std::size_t>(1, pending.size()))));
  const bool in_proc = c.command == Command::Simulate || c.command == Command::CompareLaws;
  // Enough batches per worker to balance the load, few enough that a worker's
  // start-up is shared by many short jobs.
  int batch = o.batch;
  if (batch <= 0)
    batch = in_proc ? std::clamp(static_cast<int>(pending.size() / (static_cast<std::size_t>(s.workers) * 4)), 1, 16) : 1;
  s.batch = batch;
  const int max_attempts = 1 + std::max(0, o.retries);

  std::deque<Batch> queue;
  for (std::size_t i = 0; i < pending.size(); i += static_cast<std::size_t>(batch)) {
    Batch b;
    b.ids.assign(pending.begin() + static_cast<std::ptrdiff_t>(i),
                 pending.begin() + static_cast<std::ptrdiff_t>(std::min(pending.size(), i + static_cast<std::size_t>(batch))));
    queue.push_back(std::move(b));
  }

  struct sigaction sa {};
  sa.sa_handler = on_stop;
  sigemptyset(&sa.sa_mask);
  struct sigaction old_int {}, old_term {};
  sigaction(SIGINT, &sa, &old_int);
  sigaction(SIGTERM, &sa, &old_term);
  g_stop = 0;

  std::vector<Worker> workers;
  std::size_t finished_now = 0;
  const bool tty = isatty(2);
  auto last_print = Clock::now() - std::chrono::hours(1);
  std::string last_line;
  const auto progress = [&](bool force) {
    if (o.quiet) return;
    std::size_t running = 0;
    for (const auto& w : workers) running += w.busy ? 1 : 0;
    const double el = std::chrono::duration<double>(Clock::now() - t0).count();
    const std::size_t left = s.total - s.ok - s.failed;
    const double eta = finished_now ? el / static_cast<double>(finished_now) * static_cast<double>(left) : -1;
    const std::string line = fmt::format("campaign {}: {}/{} done, {} failed, {} running, {} left", c.name,
                                         s.ok + s.failed, s.total, s.failed, running,
                                         left == 0 ? "00:00:00" : clock_text(eta));
    const auto now = Clock::now();
    if (!force && (line == last_line || now - last_print < std::chrono::seconds(tty ? 0 : 5))) return;
    if (tty) std::fprintf(stderr, "\r%s\033[K%s", line.c_str(), force ? "\n" : "");
    else std::fprintf(stderr, "%s\n", line.c_str());
    last_line = line;
    last_print = now;
  };

  const auto settle = [&](Worker& w, int wstatus) {
    const int status = WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : 128 + (WIFSIGNALED(wstatus) ? WTERMSIG(wstatus) : 0);
    // A worker that failed before beginning any job (it could not start, or refused its input): the
    // batch's first job pays the attempt, so that a worker that never works cannot loop for ever.
    if (w.started.empty() && status != 0 && !w.batch.ids.empty()) {
      w.started.insert(w.batch.ids.front());
      w.failed_status[w.batch.ids.front()] = status;
      w.early_exit = true;
    }
    Batch unbegun{{}, w.batch.attempt};  // the rest of a batch its worker did not reach: one batch again
    for (const auto& id : w.batch.ids) {
      if (w.counted.count(id)) continue;
      if (auto r = read_result(c, id)) {
        ++s.ran;
        ++finished_now;
        (r->value("status", "") == "ok" ? s.ok : s.failed) += 1;
        continue;
      }
      if (!w.started.count(id)) {
        unbegun.ids.push_back(id);
        continue;
      }
      const int st = w.failed_status.count(id) ? w.failed_status[id] : status;
      if (w.batch.attempt < max_attempts) {
        queue.push_front({{id}, w.batch.attempt + 1});
      } else {
        record_lost(c, find_job(jobs, id), w.batch.attempt, st,
                    w.early_exit ? fmt::format("its worker exited with status {} before beginning (see {}/logs/workers.log)", st, c.out)
                                 : fmt::format("its worker exited with status {} during the job", st),
                    "local");
        ++s.ran;
        ++finished_now;
        ++s.failed;
      }
    }
    if (!unbegun.ids.empty()) queue.push_front(std::move(unbegun));
  };

  while ((!queue.empty() || !workers.empty()) && !g_stop) {
    while (!queue.empty() && static_cast<int>(workers.size()) < s.workers) {
      Worker w;
      w.batch = queue.front();
      queue.pop_front();
      w.pid = spawn_worker(c, w.batch, max_attempts, w.fd);
      workers.push_back(std::move(w));
    }
    std::vector<pollfd> fds;
    for (const auto& w : workers) fds.push_back({w.fd, POLLIN, 0});
    const int n = poll(fds.data(), fds.size(), 500);
    if (n < 0 && errno != EINTR) throw std::runtime_error(fmt::format("poll: {}", std::strerror(errno)));
    for (std::size_t i = workers.size(); i-- > 0;) {
      if (n <= 0 || !(fds[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      Worker& w = workers[i];
      char buf[4096];
      const ssize_t got = read(w.fd, buf, sizeof buf);
      if (got > 0) {
        w.buf.append(buf, static_cast<std::size_t>(got));
        for (std::size_t nl; (nl = w.buf.find('\n')) != std::string::npos;) {
          const std::string line = w.buf.substr(0, nl);
          w.buf.erase(0, nl + 1);
          char word[16] = {}, id[128] = {};
          int st = 0;
          const int k = std::sscanf(line.c_str(), "%15s %127s %d", word, id, &st);
          if (k < 2) continue;
          if (!std::strcmp(word, "start")) {
            w.started.insert(id);
            w.busy = true;
          } else if (!std::strcmp(word, "ok")) {
            w.counted.insert(id);
            ++s.ran;
            ++s.ok;
            ++finished_now;
            w.busy = false;
          } else if (!std::strcmp(word, "fail")) {
            w.failed_status[id] = k == 3 ? st : 1;
            w.busy = false;
            if (w.batch.attempt >= max_attempts) {  // the worker recorded it as failed
              w.counted.insert(id);
              ++s.ran;
              ++s.failed;
              ++finished_now;
            }
          }
        }
        continue;
      }
      if (got < 0 && errno == EINTR) continue;
      close(w.fd);
      int wstatus = 0;
      while (waitpid(w.pid, &wstatus, 0) < 0 && errno == EINTR) {
      }
      settle(w, wstatus);
      workers.erase(workers.begin() + static_cast<std::ptrdiff_t>(i));
    }
    progress(false);
  }
  if (g_stop) {
    for (auto& w : workers) kill(w.pid, SIGTERM);
    for (auto& w : workers) {
      int st = 0;
      waitpid(w.pid, &st, 0);
      close(w.fd);
    }
  }
  sigaction(SIGINT, &old_int, nullptr);
  sigaction(SIGTERM, &old_term, nullptr);
  progress(true);
  if (g_stop) throw Interrupted("interrupted: run again to resume (jobs with a result are kept)");
  s.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  s.complete = s.ok + s.failed == s.total;
  return s;
}

}  // namespace qcar::campaign
