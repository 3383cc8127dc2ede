// The common command-line pieces (cli.h).
#include "qcar/cli/cli.h"

#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <iostream>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "qcar/cli/params.h"
#include "qcar/config/load.h"

namespace qcar::cli {
namespace {
int g_exit_code = 0;
}  // namespace

const char* const kLawHelp =
    "Control law: pa (pole assignment) | passive (ua = 0) | lqr | skyhook | groundhook | plugin:PATH.so "
    "(docs/laws.md)";

void add_common_options(CLI::App& app, CommonOptions& o, unsigned which) {
  if (which & kDomain) app.add_option("--domain", o.domain, "DDS domain id")->check(CLI::Range(0, 232))->capture_default_str();
  if (which & kTiming)
    app.add_option("--timing", o.timing,
                   "Timing mode (the QoS profile set): lockstep (advance when the command arrives), realtime "
                   "(wall clock, best effort), realtime_reliable (wall clock, reliable)")
        ->check(CLI::IsMember({"lockstep", "realtime", "realtime_reliable"}))
        ->capture_default_str();
  if (which & kTransport)
    app.add_option("--transport", o.transport, "DDS transport: shm (same host), udp (hosts), datasharing")
        ->check(CLI::IsMember({"shm", "udp", "datasharing"}))
        ->capture_default_str();
  if (which & kProfiles)
    app.add_option("--profiles", o.profiles,
                   "QoS profiles XML (default: $QCAR_PROFILES, then ../share/qcar/qcar_profiles.xml next to the "
                   "executable)");
  if (which & kParams)
    app.add_option("--params", o.params,
                   "Parameter file (TOML; may be a partial overlay; default: the built-in reference set)");
  if (which & kPreset)
    app.add_option("--preset", o.preset,
                   "Parameter preset: table (the reference values) or paper-design (kt and V from [paper_design])")
        ->check(CLI::IsMember({"table", "paper-design"}))
        ->capture_default_str();
  if (which & kRate)
    app.add_option("--rate", o.rate, "Control rate [Hz] (default: the parameter set's simulation.control_rate, 1000)")
        ->check(CLI::PositiveNumber);
  if (which & kRig) app.add_option("--rig", o.rig, "Rig id (the key of every per-rig topic)")->capture_default_str();
  if (which & kName) app.add_option("--name", o.name, "Process name (DDS participant, qcar/status)")->capture_default_str();
  if (which & kQuiet) app.add_flag("--quiet", o.quiet, "No progress or summary lines on stderr (errors still)");
  if (which & kLaw) app.add_option("--law,--controller", o.law, kLawHelp)->capture_default_str();
  if (which & kRealtime) {
    app.add_option("--rt-priority", o.rt_priority,
                   "SCHED_FIFO priority 1-99 for the process and every thread it starts (Fast DDS's too), memory "
                   "locked and pre-faulted; 0: off (docs/realtime.md). Refused (exit 2) when it cannot be had")
        ->check(CLI::Range(0, 99))
        ->capture_default_str();
    app.add_option("--cpus", o.cpus, "CPU affinity of the process, e.g. 0, 0,2 or 1-3 (default: unchanged)");
  }
}

void JsonOutput::write(const std::string& text) const {
  if (file.empty()) {
    std::cout << text << "\n" << std::flush;
    return;
  }
  try {
    write_file_atomic(file, text + "\n");
  } catch (const std::exception& e) {
    throw std::runtime_error(fmt::format("--json {}: {}", file, e.what()));
  }
}

CLI::Option* add_json_option(CLI::App& app, JsonOutput& out, const std::string& what) {
  // expected(0, 1): `--json` alone writes to stdout; an option after it
  // (`--json --quiet`) is never taken as its FILE.
  return app
      .add_option_function<std::vector<std::string>>(
          "--json",
          [&out](const std::vector<std::string>& v) {
            out.on = true;
            out.file = v.empty() ? std::string() : v.front();
          },
          "Write " + what + " as JSON to FILE, or to stdout when no FILE is given")
      ->expected(0, 1)
      ->type_name("[FILE]");
}

config::Params load_params(const std::string& params_file, const std::string& preset) {
  try {
    return config::load_params(params_file, preset);
  } catch (const config::ConfigError& e) {
    throw UsageError(e.what());
  }
}

void write_file_atomic(const std::string& path, const std::string& text) {
  const std::string tmp = fmt::format("{}.tmp.{}", path, ::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(fmt::format("cannot write '{}'", path));
    out << text;
    out.flush();
    if (!out) {
      std::remove(tmp.c_str());
      throw std::runtime_error(fmt::format("writing '{}' failed", path));
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw std::runtime_error(fmt::format("cannot move the output into '{}'", path));
  }
}

void set_exit_code(int code) { g_exit_code = code; }
int exit_code() { return g_exit_code; }

}  // namespace qcar::cli
