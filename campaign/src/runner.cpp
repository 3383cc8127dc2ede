// One job: its parameter file, the run (in-process or a child qcar), its
// figures, its result file (runner.h).
#include "qcar/campaign/runner.h"

#include "qcar/cli/cli.h"

#include <fcntl.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "qcar/config/load.h"
#include "qcar/config/provenance.h"
#include "qcar/controller/law.h"
#include "qcar/plant/rig.h"
#include "qcar/road/road.h"
#include "qcar/sim/compare_laws.h"

namespace qcar::campaign {
namespace fs = std::filesystem;
namespace {

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void append_log(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::app | std::ios::binary);
  out << text;
  if (!text.empty() && text.back() != '\n') out << '\n';
}

ordered_json num(double x) { return std::isfinite(x) ? ordered_json(x) : ordered_json(nullptr); }

void law_figures(ordered_json& f, const std::string& prefix, const sim::LawFigures& l) {
  f[prefix + "ab_rms"] = num(l.ab_rms);
  f[prefix + "aw_rms"] = l.wk ? num(l.aw_rms) : ordered_json(nullptr);
  f[prefix + "aw_crest"] = l.wk ? num(l.aw_crest) : ordered_json(nullptr);
  f[prefix + "vdv"] = l.wk ? num(l.vdv) : ordered_json(nullptr);
  f[prefix + "travel_max"] = num(l.susp_max);
  f[prefix + "travel_rms"] = num(l.susp_rms);
  f[prefix + "tyre_load_max"] = num(l.tyre_load_max);
  f[prefix + "tyre_load_rms"] = num(l.tyre_load_rms);
  f[prefix + "tyre_load_ratio"] = num(l.tyre_load_ratio);
  f[prefix + "ua_max"] = num(l.ua_max);
}

Outcome in_process(const Campaign& c, const Job& j) {
  Outcome o;
  sim::CompareSpec spec;
  spec.params = config::apply_preset(config::parse_params_overlay(j.params_toml, params_path(c, j.id)),
                                     config::preset_from_string(c.preset));
  spec.mode = plant::mode_from_string(c.command == Command::CompareLaws ? "active" : j.mode);
  spec.road = road::RoadSpec::parse(j.road);
  spec.duration = j.duration;
  spec.laws = c.command == Command::CompareLaws ? c.laws : std::vector<std::string>{controller::law_spec(j.law, j.law_config)};
  const auto figs = sim::compare_laws(spec);
  for (std::size_t i = 0; i < figs.size(); ++i)
    law_figures(o.figures, c.command == Command::CompareLaws ? c.laws[i] + "." : "", figs[i]);
  o.ok = true;
  return o;
}

double at(const nlohmann::json& j, std::initializer_list<const char*> path) {
  const nlohmann::json* p = &j;
  for (const char* k : path) {
    if (!p->is_object() || !p->contains(k)) return std::nan("");
    p = &p->at(k);
  }
  return p->is_number() ? p->get<double>() : std::nan("");
}

// Figures from `qcar run --json` / `qcar diagnose --json`.
ordered_json child_figures(const Campaign& c, const nlohmann::json& j) {
  ordered_json f;
  if (c.command == Command::Run) {
    const auto peak = [&](const char* sig) {
      return std::max(std::abs(at(j, {"response", sig, "max"})), std::abs(at(j, {"response", sig, "min"})));
    };
    f["ab_rms"] = num(at(j, {"response", "body_acceleration", "rms"}));
    f["ab_max"] = num(peak("body_acceleration"));
    f["travel_max"] = num(peak("suspension_displacement"));
    f["travel_rms"] = num(at(j, {"response", "suspension_displacement", "rms"}));
    f["tyre_defl_rms"] = num(at(j, {"response", "tyre_deflection", "rms"}));
    f["ua_max"] = num(peak("ua"));
    f["fallback_periods"] = num(at(j, {"plant", "fallback_periods"}));
    f["late_commands"] = num(at(j, {"plant", "late_commands"}));
    f["missing_commands"] = num(at(j, {"plant", "missing_commands"}));
    return f;
  }
  f["verdict"] = j.value("verdict", "");
  std::string causes;
  if (j.contains("causes"))
    for (const auto& cause : j["causes"]) causes += (causes.empty() ? "" : "+") + cause.value("name", "?");
  f["causes"] = causes.empty() ? "none" : causes;
  double gain = std::nan(""), ratio = std::nan("");
  if (j.contains("gain") && j["gain"].contains("improvement_pct"))
    for (const auto& [k, v] : j["gain"]["improvement_pct"].items())
      if (v.is_number()) gain = std::isnan(gain) ? v.get<double>() : std::max(gain, v.get<double>());
  if (j.contains("baseline") && j["baseline"].contains("rms_over_noise"))
    for (const auto& [k, v] : j["baseline"]["rms_over_noise"].items())
      if (v.is_number()) ratio = std::isnan(ratio) ? v.get<double>() : std::max(ratio, v.get<double>());
  f["gain_pct"] = num(gain);
  f["rms_over_noise_max"] = num(ratio);
  return f;
}

// Runs argv with stdout to out_file and stderr appended to the log; the exit status (128 + signal when killed).
int spawn_wait(const std::vector<std::string>& argv, const std::string& out_file, const std::string& log) {
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error(fmt::format("fork: {}", std::strerror(errno)));
  if (pid == 0) {
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    const int out = open(out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int err = open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (out < 0 || err < 0) _exit(127);
    dup2(out, 1);
    dup2(err, 2);
    const int devnull = open("/dev/null", O_RDONLY);
    if (devnull >= 0) dup2(devnull, 0);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execv(args[0], args.data());
    _exit(127);
  }
  int st = 0;
  while (waitpid(pid, &st, 0) < 0 && errno == EINTR) {
  }
  if (WIFEXITED(st)) return WEXITSTATUS(st);
  if (WIFSIGNALED(st)) return 128 + WTERMSIG(st);
  return 1;
}

std::string host_name() {
  char h[256] = {};
  gethostname(h, sizeof h - 1);
  return h;
}

}  // namespace

std::string self_executable() {
  std::error_code ec;
  const auto p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string("qcar") : p.string();
}

void make_folders(const Campaign& c) {
  for (const char* d : {"jobs", "logs", "params"}) {
    std::error_code ec;
    fs::create_directories(fs::path(c.out) / d, ec);
    if (ec) throw std::runtime_error(fmt::format("cannot create '{}': {}", (fs::path(c.out) / d).string(), ec.message()));
  }
}

void write_atomic(const std::string& path, const std::string& text) { cli::write_file_atomic(path, text); }

Outcome execute_job(const Campaign& c, const Job& j, const std::string& qcar) {
  const std::string log = log_path(c, j.id);
  const auto argv = job_command(c, j, qcar);
  Outcome o;
  o.command = shell_join(argv);
  try {
    write_atomic(params_path(c, j.id), j.params_toml);
    append_log(log, fmt::format("== {} on {} (pid {}): {}", j.id, host_name(), static_cast<long>(getpid()), o.command));
    if (c.command == Command::Simulate || c.command == Command::CompareLaws) {
      Outcome r = in_process(c, j);
      r.command = o.command;
      return r;
    }
    const std::string stdout_file = c.out + "/logs/" + j.id + ".stdout";
    const std::string out = c.command == Command::Diagnose ? c.out + "/logs/" + j.id + ".json" : stdout_file;
    std::remove(out.c_str());
    o.exit_status = spawn_wait(argv, stdout_file, log);
    if (o.exit_status != 0) {
      o.error = fmt::format("{} exited with status {}", argv[1], o.exit_status);
      append_log(log, o.error);
      return o;
    }
    const auto text = read_text(out);
    nlohmann::json parsed;
    try {
      parsed = nlohmann::json::parse(text);
    } catch (const std::exception& e) {
      o.exit_status = 1;
      o.error = fmt::format("{} --json printed no JSON: {}", argv[1], e.what());
      append_log(log, o.error);
      return o;
    }
    o.figures = child_figures(c, parsed);
    o.ok = true;
  } catch (const std::exception& e) {
    o.ok = false;
    o.exit_status = 1;
    o.error = e.what();
    append_log(log, fmt::format("error: {}", e.what()));
  }
  return o;
}

ordered_json result_json(const Campaign& c, const Job& j, const Outcome& o, double wall_s, int attempts,
                         const std::string& engine) {
  ordered_json r;
  r["id"] = j.id;
  r["index"] = j.index;
  r["status"] = o.ok ? "ok" : "failed";
  ordered_json f = ordered_json::object();
  for (const auto& [k, v] : j.factors) {
    if (const auto* d = std::get_if<double>(&v)) f[k] = *d;
    else if (const auto* s = std::get_if<std::string>(&v)) f[k] = *s;
    else f[k] = std::get<bool>(v);
  }
  r["factors"] = f;
  ordered_json figs = ordered_json::object();
  for (const auto& name : c.figures) figs[name] = o.figures.contains(name) ? o.figures[name] : ordered_json(nullptr);
  r["figures"] = figs;
  r["command"] = o.command;
  // simulate and compare-laws jobs run in the worker (the command is their one-case equivalent).
  r["ran_as"] = c.command == Command::Simulate || c.command == Command::CompareLaws ? "in-process" : "child process";
  r["attempts"] = attempts;
  r["exit_status"] = o.exit_status;
  if (!o.ok) {
    r["error"] = o.error;
    r["log_tail"] = tail_lines(log_path(c, j.id), 10);
  }
  r["provenance"] = {{"qcar_version", config::qcar_version()},
                     {"qcar_commit", config::qcar_commit()},
                     {"params_hash", j.params_hash},
                     {"params_file", params_path(c, j.id)},
                     {"road", j.road},
                     {"host", host_name()},
                     {"engine", engine},
                     {"wall_time_s", wall_s}};
  return r;
}

void write_result(const Campaign& c, const Job& j, const ordered_json& result) {
  write_atomic(result_path(c, j.id), result.dump(2) + "\n");
}

std::optional<ordered_json> read_result(const Campaign& c, const std::string& id) {
  const std::string path = result_path(c, id);
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return std::nullopt;
  try {
    auto j = ordered_json::parse(read_text(path));
    if (j.is_object() && j.value("id", "") == id && j.contains("status")) return j;
  } catch (const std::exception&) {
  }
  return std::nullopt;
}

std::vector<std::string> tail_lines(const std::string& path, std::size_t n) {
  std::ifstream in(path);
  std::deque<std::string> d;
  for (std::string l; std::getline(in, l);) {
    d.push_back(l);
    if (d.size() > n) d.pop_front();
  }
  return {d.begin(), d.end()};
}

}  // namespace qcar::campaign
