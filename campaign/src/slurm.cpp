// The Slurm engine (engine.h): one `sbatch --array` per round, each array
// task a `qcar campaign worker` over its share of the round's job ids.
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

#include <fmt/format.h>

#include "qcar/campaign/engine.h"
#include "qcar/campaign/runner.h"

namespace qcar::campaign {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;

struct Captured {
  int status = 0;
  std::string out;
};

Captured capture(const std::string& cmd) {
  Captured c;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) throw std::runtime_error(fmt::format("cannot run: {}", cmd));
  char buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) c.out.append(buf, n);
  const int st = pclose(p);
  c.status = WIFEXITED(st) ? WEXITSTATUS(st) : 128;
  return c;
}

std::size_t count_results(const Campaign& c, const std::vector<Job>& jobs, std::size_t* failed) {
  std::size_t n = 0;
  if (failed) *failed = 0;
  for (const auto& j : jobs)
    if (auto r = read_result(c, j.id)) {
      ++n;
      if (failed && r->value("status", "") != "ok") ++*failed;
    }
  return n;
}

}  // namespace

RunSummary run_slurm(const Campaign& c, const std::vector<Job>& jobs, const RunOptions& o) {
  make_folders(c);
  const std::string dir = c.out + "/slurm";
  fs::create_directories(dir);
  RunSummary s;
  s.total = jobs.size();
  const auto t0 = Clock::now();
  const int max_attempts = 1 + std::max(0, o.retries);
  // A task's scheduling and start-up cost about a second on Slurm (docs/campaign.md): short in-process jobs share it.
  const bool in_proc = c.command == Command::Simulate || c.command == Command::CompareLaws;
  const int per_task = o.per_task > 0 ? o.per_task : (in_proc ? 10 : 1);
  s.batch = per_task;
  s.skipped = count_results(c, jobs, nullptr);
  const auto finish = [&] {
    std::size_t failed = 0;
    const std::size_t done = count_results(c, jobs, &failed);
    s.ok = done - failed;
    s.failed = failed;
    s.ran = done - s.skipped;
    s.complete = done == s.total;
    s.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
    return s;
  };

  // squeue lists an array while any of its tasks is pending or running.
  const auto in_queue = [&](const std::string& id) {
    const auto q = capture(shell_join({o.squeue, "-h", "-j", id, "-o", "%i %T"}));
    if (q.status != 0 && q.out.find("Invalid job id") != std::string::npos) return std::string();
    if (q.status != 0) throw std::runtime_error(fmt::format("squeue failed: {}", q.out));
    return q.out.find_first_not_of(" \n") == std::string::npos ? std::string() : q.out;
  };
  const auto wait_array = [&](const std::string& id) {
    std::string last;
    auto last_print = Clock::now() - std::chrono::hours(1);
    for (;;) {
      const std::string q = in_queue(id);
      std::size_t failed = 0;
      const std::size_t done = count_results(c, jobs, &failed);
      std::size_t running = 0;
      for (std::size_t p = 0; (p = q.find("RUNNING", p)) != std::string::npos; ++p) ++running;
      const double el = std::chrono::duration<double>(Clock::now() - t0).count();
      const std::size_t now_done = done - s.skipped;
      const double eta = now_done ? el / static_cast<double>(now_done) * static_cast<double>(s.total - done) : -1;
      const std::string line = fmt::format("campaign {}: {}/{} done, {} failed, {} running, {} left", c.name, done,
                                           s.total, failed, running,
                                           eta < 0 ? std::string("?") : fmt::format("{:.0f} s", eta));
      if (!o.quiet && line != last && Clock::now() - last_print > std::chrono::seconds(2)) {
        std::fprintf(stderr, "%s\n", line.c_str());
        last = line;
        last_print = Clock::now();
      }
      if (q.empty()) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
  };

  // An array an earlier `run` submitted and that is still queued: wait for it rather than run its jobs twice.
  const std::string active = dir + "/active-array";
  if (fs::exists(active)) {
    std::ifstream in(active);
    std::string id;
    in >> id;
    if (!id.empty() && !in_queue(id).empty()) {
      s.slurm_job = id;
      if (!o.quiet) std::fprintf(stderr, "campaign %s: Slurm array %s of an earlier run is still queued: waiting for it\n", c.name.c_str(), id.c_str());
      if (!o.wait) return finish();
      wait_array(id);
    }
  }

  int submission = 1;
  while (fs::exists(fmt::format("{}/submit-{}.ids", dir, submission))) ++submission;
  for (int round = 1; round <= max_attempts; ++round, ++submission) {
    std::vector<std::string> pending;
    for (const auto& j : jobs)
      if (!read_result(c, j.id)) pending.push_back(j.id);
    if (pending.empty()) break;
    // Files of their own per submission: a task reads its ids when it starts, maybe long after.
    const std::string ids_file = fmt::format("{}/submit-{}.ids", dir, submission);
    std::string ids;
    for (const auto& id : pending) ids += id + "\n";
    write_atomic(ids_file, ids);
    const std::size_t tasks = (pending.size() + static_cast<std::size_t>(per_task) - 1) / static_cast<std::size_t>(per_task);
    const std::string script = fmt::format("{}/task-{}.sh", dir, submission);
    write_atomic(script,
                 fmt::format("#!/bin/sh\n"
                             "# qcar campaign {}: a Slurm array task of submission {} (attempt {}): {} jobs of {}\n"
                             "exec {} campaign worker {} --out {} --ids-file {} --task \"${{SLURM_ARRAY_TASK_ID}}\" "
                             "--per-task {} --attempt {} --max-attempts {} --engine slurm\n",
                             c.name, submission, round, per_task, ids_file, shell_join({self_executable()}),
                             shell_join({c.file}), shell_join({c.out}), shell_join({ids_file}), per_task, round,
                             max_attempts));
    fs::permissions(script, fs::perms::owner_all | fs::perms::group_read | fs::perms::others_read);
    std::vector<std::string> argv{o.sbatch, "--parsable", fmt::format("--array=0-{}", tasks - 1),
                                  "--job-name=qcar-" + c.name, "--output=" + dir + "/task-%A_%a.out",
                                  "--chdir=" + c.out};
    if (!o.partition.empty()) argv.push_back("--partition=" + o.partition);
    if (!o.time.empty()) argv.push_back("--time=" + o.time);
    if (!o.mem.empty()) argv.push_back("--mem=" + o.mem);
    argv.push_back(script);
    const auto sub = capture(shell_join(argv));
    if (sub.status != 0) throw std::runtime_error(fmt::format("sbatch failed (status {}): {}", sub.status, sub.out));
    const std::string id = sub.out.substr(0, sub.out.find_first_of(";\n"));
    write_atomic(active, id + "\n");
    s.slurm_job = id;
    s.workers = static_cast<int>(tasks);
    if (!o.quiet)
      std::fprintf(stderr, "campaign %s: submitted Slurm array %s (%zu tasks, %zu jobs, attempt %d)\n", c.name.c_str(),
                   id.c_str(), tasks, pending.size(), round);
    if (!o.wait) return finish();
    wait_array(id);
    if (round == max_attempts)
      for (const auto& j : jobs)
        if (!read_result(c, j.id))
          record_lost(c, j, round, 1,
                      fmt::format("no result after Slurm array {} (the task was killed or crashed; see {}/task-{}_*.out)",
                                  id, dir, id),
                      "slurm");
  }
  std::error_code ec;
  fs::remove(active, ec);
  return finish();
}

}  // namespace qcar::campaign
