// The node skeleton (node.h).
#include "qcar/idl/node.h"

#include <sys/prctl.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

namespace qcar::idl {

void JsonOutput::write(const std::string& text) const {
  if (file.empty()) {
    std::cout << text << "\n" << std::flush;
    return;
  }
  namespace fs = std::filesystem;
  const std::string tmp = file + ".tmp." + std::to_string(getpid());
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw std::runtime_error("--json " + file + ": cannot write " + tmp);
    f << text << "\n";
    f.close();
    if (!f) throw std::runtime_error("--json " + file + ": writing " + tmp + " failed");
  }
  std::error_code ec;
  fs::rename(tmp, file, ec);
  if (ec) {
    fs::remove(tmp);
    throw std::runtime_error("--json " + file + ": " + ec.message());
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

void add_common_options(CLI::App& app, NodeOptions& o, unsigned which) {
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
    app.add_option("--preset", o.preset, "Parameter preset: table (the reference values) or paper-design (kt and V from [paper_design])")
        ->check(CLI::IsMember({"table", "paper-design"}))
        ->capture_default_str();
  if (which & kRate)
    app.add_option("--rate", o.rate, "Control rate [Hz] (default: the parameter set's simulation.control_rate, 1000)")
        ->check(CLI::PositiveNumber);
  if (which & kRig) app.add_option("--rig", o.rig, "Rig id (the key of every per-rig topic)")->capture_default_str();
  if (which & kName) app.add_option("--name", o.name, "Process name (DDS participant, qcar/status)")->capture_default_str();
  if (which & kQuiet) app.add_flag("--quiet", o.quiet, "No progress or summary lines on stderr (errors still)");
}

Node::Node(std::string program, std::string description, unsigned which, NodeOptions defaults)
    : program_(std::move(program)), which_(which), o_(std::move(defaults)), app_(std::move(description), program_) {
  add_common_options(app_, o_, which_);
  app_.footer("Exit codes: 0 ok, 1 failure, 2 bad input (usage, files, configs), 130 stopped by a signal.");
}

void Node::note(const std::string& line) const {
  if (!o_.quiet) std::fprintf(stderr, "%s: %s\n", program_.c_str(), line.c_str());
}

int report_exception(const std::string& program, std::exception_ptr e) {
  try {
    std::rethrow_exception(e);
  } catch (const BadInput& x) {
    std::fprintf(stderr, "%s: error: %s\n", program.c_str(), x.what());
    return kExitBadInput;
  } catch (const std::invalid_argument& x) {
    std::fprintf(stderr, "%s: error: %s\n", program.c_str(), x.what());
    return kExitBadInput;
  } catch (const CLI::Error& x) {
    std::fprintf(stderr, "%s: error: %s\n", program.c_str(), x.what());
    return kExitBadInput;
  } catch (const std::exception& x) {
    std::fprintf(stderr, "%s: error: %s\n", program.c_str(), x.what());
    return kExitFailure;
  } catch (...) {
    std::fprintf(stderr, "%s: error: unknown exception\n", program.c_str());
    return kExitFailure;
  }
}

int Node::run(int argc, char** argv, const std::function<void()>& prepare, const std::function<int()>& body) {
  try {
    app_.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app_.exit(e);  // prints help (0) or the usage error
    return code == 0 ? kExitOk : kExitBadInput;
  }
  prctl(PR_SET_PDEATHSIG, SIGTERM);  // never outlive a launching `qcar run`
  try {
    if (which_ & kTiming) (void)o_.timing_mode();
    if (which_ & kTransport) (void)o_.transport_mode();
    if (prepare) prepare();
  } catch (...) {
    const int code = report_exception(program_, std::current_exception());
    return code == kExitFailure ? kExitBadInput : code;
  }
  try {
    install_stop_handlers();
    if (which_ & kProfiles) {
      try {
        load_profiles(find_profiles_file(o_.profiles));
      } catch (const std::exception& e) {
        throw BadInput(e.what());
      }
    }
    const int code = body ? body() : kExitOk;
    const int exit_code = code == kExitOk && g_stop.load() ? kExitStopped : code;
    arm_teardown_deadline(std::chrono::seconds(5), exit_code);  // what is left: static destructors
    return exit_code;
  } catch (...) {
    const int code = report_exception(program_, std::current_exception());
    arm_teardown_deadline(std::chrono::seconds(5), code);
    return code;
  }
}

}  // namespace qcar::idl
