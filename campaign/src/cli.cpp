// `qcar campaign ...` (cli.h).
#include "qcar/campaign/cli.h"

#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <set>
#include <sstream>
#include <thread>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "qcar/campaign/aggregate.h"
#include "qcar/campaign/campaign.h"
#include "qcar/campaign/engine.h"
#include "qcar/campaign/runner.h"
#include "qcar/cli/cli.h"

namespace qcar::campaign {
namespace fs = std::filesystem;
namespace {

struct Options {
  std::string file, out;
  bool json = false;
  RunOptions run;
  // worker
  std::string ids, ids_file;
  int task = -1, per_task = 1, attempt = 1, max_attempts = 1;
  std::string engine = "local";
  std::string job;
};

// The campaign and its jobs, or UsageError (exit 2) before anything is written.
std::pair<Campaign, std::vector<Job>> load(const Options& o, bool check_laws = true,
                                           const std::set<std::string>* resolve_only = nullptr) {
  try {
    Campaign c = load_campaign(o.file);
    if (!o.out.empty()) c.out = fs::absolute(o.out).lexically_normal().string();
    auto jobs = make_jobs(c, check_laws, resolve_only);
    return {std::move(c), std::move(jobs)};
  } catch (const CampaignError& e) {
    throw cli::UsageError(e.what());
  }
}

std::string factors_text(const Job& j) {
  std::string s;
  for (const auto& [k, v] : j.factors) s += (s.empty() ? "" : " ") + k + "=" + format_value(v);
  return s.empty() ? "-" : s;
}

std::vector<std::string> campaign_job_argv(const Campaign& c, const Job& j) {
  return {self_executable(), "campaign", "job", c.file, j.id, "--out", c.out};
}

void plan(const Options& o) {
  const auto [c, jobs] = load(o);
  if (o.json) {
    ordered_json a = ordered_json::array();
    for (const auto& j : jobs) {
      ordered_json f = ordered_json::object();
      for (const auto& [k, v] : j.factors) {
        if (const auto* d = std::get_if<double>(&v)) f[k] = *d;
        else if (const auto* t = std::get_if<std::string>(&v)) f[k] = *t;
        else f[k] = std::get<bool>(v);
      }
      a.push_back({{"id", j.id},
                   {"factors", f},
                   {"command", shell_join(campaign_job_argv(c, j))},
                   {"equivalent", shell_join(job_command(c, j, self_executable()))},
                   {"params_hash", j.params_hash}});
    }
    std::cout << ordered_json{{"campaign", c.name}, {"out", c.out}, {"jobs", a}}.dump(2) << "\n";
    return;
  }
  for (const auto& j : jobs)
    std::cout << j.id << '\t' << factors_text(j) << '\t' << shell_join(campaign_job_argv(c, j)) << '\n';
}

void print_summary(const Options& o, const Campaign& c, const RunSummary& s) {
  const double rate = s.wall_s > 0 ? static_cast<double>(s.ran) / s.wall_s : 0;
  if (o.json) {
    ordered_json j{{"campaign", c.name},       {"engine", o.run.engine},   {"jobs", s.total},
                   {"skipped", s.skipped},     {"ran", s.ran},             {"ok", s.ok},
                   {"failed", s.failed},       {"workers", s.workers},     {"batch", s.batch},
                   {"wall_time_s", s.wall_s},  {"jobs_per_s", rate},       {"complete", s.complete},
                   {"out", c.out}};
    if (!s.slurm_job.empty()) j["slurm_job"] = s.slurm_job;
    if (s.complete) {
      j["results_csv"] = c.out + "/results.csv";
      j["report_html"] = c.out + "/report.html";
    }
    std::cout << j.dump(2) << "\n";
    return;
  }
  fmt::print("qcar campaign {}: {} jobs, {} already done, {} ran ({} ok, {} failed in all) in {:.2f} s ({:.2f} jobs/s, {} {})\n",
             c.name, s.total, s.skipped, s.ran, s.ok, s.failed, s.wall_s, rate, s.workers,
             o.run.engine == "slurm" ? "array tasks" : "workers");
  if (s.complete) fmt::print("  {}/results.csv\n  {}/report.html\n", c.out, c.out);
  else fmt::print("  not complete: `qcar campaign status {}`; `run` again resumes\n", o.file);
}

void run(const Options& o) {
  if (o.run.engine != "local" && o.run.engine != "slurm") throw cli::UsageError("--engine: expected local | slurm");
  if (o.run.retries < 0) throw cli::UsageError("--retries must be >= 0");
  const auto [c, jobs] = load(o);
  RunSummary s;
  try {
    s = o.run.engine == "slurm" ? run_slurm(c, jobs, o.run) : run_local(c, jobs, o.run);
  } catch (const Interrupted& e) {
    fmt::print(stderr, "qcar campaign {}: {}\n", c.name, e.what());
    cli::set_exit_code(130);
    return;
  }
  if (s.complete) write_aggregate(c, jobs);
  print_summary(o, c, s);
  if (s.failed) cli::set_exit_code(1);
}

void show_status(const Options& o) {
  const std::set<std::string> none;
  const auto [c, jobs] = load(o, false, &none);
  const Status s = status(c, jobs);
  if (o.json) {
    std::cout << ordered_json{{"campaign", c.name}, {"out", c.out},       {"jobs", s.total}, {"ok", s.ok},
                              {"failed", s.failed}, {"missing", s.missing}, {"failed_ids", s.failed_ids}}
                     .dump(2)
              << "\n";
    return;
  }
  fmt::print("qcar campaign {}: {} jobs: {} ok, {} failed, {} without a result ({})\n", c.name, s.total, s.ok, s.failed,
             s.missing, c.out);
  for (const auto& id : s.failed_ids) fmt::print("  failed: {} ({})\n", id, log_path(c, id));
}

void report(const Options& o) {
  const std::set<std::string> none;
  const auto [c, jobs] = load(o, false, &none);
  make_folders(c);
  write_aggregate(c, jobs);
  const Status s = status(c, jobs);
  fmt::print("qcar campaign {}: {} of {} jobs have a result\n  {}/results.csv\n  {}/report.html\n", c.name,
             s.ok + s.failed, s.total, c.out, c.out);
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string x; std::getline(ss, x, sep);)
    if (!x.empty()) out.push_back(x);
  return out;
}

void worker(const Options& o) {
  std::vector<std::string> ids = split(o.ids, ',');
  if (!o.ids_file.empty()) {
    std::ifstream in(o.ids_file);
    if (!in) throw cli::UsageError(fmt::format("--ids-file {}: cannot read", o.ids_file));
    std::vector<std::string> all;
    for (std::string l; std::getline(in, l);)
      if (!l.empty()) all.push_back(l);
    if (o.task < 0) throw cli::UsageError("--ids-file needs --task");
    const std::size_t b = static_cast<std::size_t>(o.task) * static_cast<std::size_t>(std::max(1, o.per_task));
    for (std::size_t i = b; i < all.size() && i < b + static_cast<std::size_t>(std::max(1, o.per_task)); ++i) ids.push_back(all[i]);
  }
  // Only this worker's jobs get their parameter sets built.
  const std::set<std::string> mine(ids.begin(), ids.end());
  const auto [c, jobs] = load(o, false, &mine);
  try {
    run_worker(c, jobs, ids, o.attempt, o.max_attempts, o.engine);
  } catch (const CampaignError& e) {
    throw cli::UsageError(e.what());
  }
}

void one_job(const Options& o) {
  const std::set<std::string> mine{o.job};
  const auto [c, jobs] = load(o, false, &mine);
  try {
    run_worker(c, jobs, {o.job}, 1, 1, "job");
  } catch (const CampaignError& e) {
    throw cli::UsageError(e.what());
  }
  const auto r = read_result(c, o.job);
  if (!r || r->value("status", "") != "ok") cli::set_exit_code(1);
}

}  // namespace

void add_campaign_command(CLI::App& app) {
  auto o = std::make_shared<Options>();
  CLI::App* cam = app.add_subcommand("campaign", "Parameter sweeps and Monte Carlo studies, locally or on Slurm (docs/campaign.md)");
  cam->require_subcommand(1);
  const auto common = [&](CLI::App* s) {
    s->add_option("campaign", o->file, "campaign file (TOML)")->required();
    s->add_option("--out", o->out, "output folder (default: the file's [campaign] out)");
  };

  CLI::App* p = cam->add_subcommand("plan", "Print the job list: id, factor values, the exact command (one line per job)");
  common(p);
  p->add_flag("--json", o->json, "the list as JSON (with each job's equivalent one-case qcar command)");
  p->callback([o] { plan(*o); });

  CLI::App* r = cam->add_subcommand("run", "Run the jobs without a result, then write results.csv and report.html");
  common(r);
  r->add_option("--engine", o->run.engine, "local | slurm (default local)")->check(CLI::IsMember({"local", "slurm"}));
  r->add_option("--jobs", o->run.jobs, "local workers (default: the machine's cores)")->check(CLI::PositiveNumber);
  r->add_option("--retries", o->run.retries, "further attempts of a failed job before it is recorded as failed (default 1)");
  r->add_option("--batch", o->run.batch, "jobs per local worker process (default: automatic)")->check(CLI::PositiveNumber);
  r->add_option("--partition", o->run.partition, "slurm: partition");
  r->add_option("--time", o->run.time, "slurm: time limit per array task (e.g. 00:10:00)");
  r->add_option("--mem", o->run.mem, "slurm: memory per array task (e.g. 1G)");
  r->add_option("--per-task", o->run.per_task, "slurm: jobs per array task (default: 10 for simulate and compare-laws, 1 for run and diagnose)")->check(CLI::PositiveNumber);
  r->add_flag("!--no-wait", o->run.wait, "slurm: submit one round and return (status shows progress; run again resumes)");
  r->add_flag("--quiet", o->run.quiet, "no progress line on stderr");
  r->add_flag("--json", o->json, "the summary as JSON on stdout (jobs/s, wall time)");
  r->callback([o] { run(*o); });

  CLI::App* s = cam->add_subcommand("status", "Jobs done, failed and without a result");
  common(s);
  s->add_flag("--json", o->json, "as JSON");
  s->callback([o] { show_status(*o); });

  CLI::App* rep = cam->add_subcommand("report", "Write results.csv and report.html from the results there are");
  common(rep);
  rep->callback([o] { report(*o); });

  // The engines' workers and external runners (GNU parallel) use these.
  CLI::App* w = cam->add_subcommand("worker", "Run the named jobs in this process (the engines start it)");
  w->group("");
  common(w);
  w->add_option("--ids", o->ids, "job ids, comma-separated");
  w->add_option("--ids-file", o->ids_file, "a file of job ids, one a line (with --task, --per-task)");
  w->add_option("--task", o->task, "array task index into --ids-file");
  w->add_option("--per-task", o->per_task, "ids per task");
  w->add_option("--attempt", o->attempt, "this attempt's number");
  w->add_option("--max-attempts", o->max_attempts, "a failure at this attempt is recorded as failed");
  w->add_option("--engine", o->engine, "engine named in the results");
  w->callback([o] { worker(*o); });

  CLI::App* j = cam->add_subcommand("job", "Run one job and write its result (what `plan` prints for each job)");
  common(j);
  j->add_option("id", o->job, "job id")->required();
  j->callback([o] { one_job(*o); });
}

}  // namespace qcar::campaign
