// The node skeleton (node.h).
#include "qcar/idl/node.h"

#include "qcar/cli/realtime.h"

#include <sys/prctl.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

namespace qcar::idl {

Node::Node(std::string program, std::string description, unsigned which, NodeOptions defaults)
    : program_(std::move(program)), which_(which | kRealtime), o_(std::move(defaults)), app_(std::move(description), program_) {
  cli::add_common_options(app_, o_, which_);
  app_.footer("Exit codes: 0 ok, 1 failure, 2 bad input (usage, files, configs), 130 stopped by a signal.");
}

void Node::note(const std::string& line) const {
  if (!o_.quiet) std::fprintf(stderr, "%s: %s\n", program_.c_str(), line.c_str());
}

void add_run_end_options(CLI::App& app, double& dead_after, bool& stay) {
  app.add_option("--dead-after", dead_after,
                 "[s] the plant may be gone (its lease expired: a link down, a partition) before this process ends "
                 "with its run (a link down for less is ridden out, as the plant's own --dead-after does)")
      ->check(CLI::Range(0.1, 3600.0))
      ->capture_default_str();
  app.add_flag("--stay", stay,
               "Keep running when the plant's run is over (default: end with it: its status says FINISHED or FAILED, "
               "or its participant is gone)");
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
    // Real-time set-up before any DDS thread exists, so that every one
    // inherits the policy, the priority and the affinity.
    const std::string rt = cli::apply_realtime({o_.rt_priority, o_.cpus});
    if (!rt.empty()) note(rt);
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
