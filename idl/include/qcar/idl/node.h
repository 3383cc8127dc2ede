#pragma once
// The node skeleton: what every qcar executable's main shares.
//
//  * the common options of qcar/cli/cli.h, with one name and one meaning
//    everywhere (docs/dds.md, "One CLI");
//  * every --help states the default and the choices of each option;
//  * PR_SET_PDEATHSIG (a node never outlives the `qcar run` that started it),
//    SIGINT/SIGTERM stop handlers (idl::g_stop), the QoS profile file loaded
//    before the body runs;
//  * --rt-priority N / --cpus LIST on every executable (qcar/cli/realtime.h):
//    SCHED_FIFO, affinity, mlockall and the stack pre-faulted, applied after
//    `prepare` and before the body (so before Fast DDS starts a thread); a
//    process that cannot get them exits 2 naming what failed;
//  * exit codes: 0 ok, 1 failure, 2 bad input (usage, files, configs, the
//    profile file), 130 stopped by a signal.
//
// A main:
//
//   int main(int argc, char** argv) {
//     qcar::idl::NodeOptions defaults;
//     defaults.name = "road";
//     qcar::idl::Node node("qcar-road", "qcar-road - road profile samples over Fast DDS",
//                          qcar::idl::kDds | qcar::idl::kParams | qcar::idl::kRate | qcar::idl::kRig | qcar::idl::kName,
//                          defaults);
//     std::string road = "step";
//     node.app().add_option("--road", road, "...")->capture_default_str();
//     return node.run(argc, argv,
//                     [&] { /* check and convert the options: any exception = bad input, exit 2 */ },
//                     [&] { /* the work: std::invalid_argument/BadInput = 2, other exceptions = 1 */ return 0; });
//   }
//
// The body's return value is the exit code; 0 becomes 130 when a stop signal
// arrived (the run was cut short).
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>

#include <CLI/CLI.hpp>

#include "qcar/cli/cli.h"
#include "qcar/idl/dds.h"

namespace qcar::idl {

// The exit codes, bad input, --json and the common options are qcar::cli's
// (no DDS): every tool spells them the same way.
using cli::kExitBadInput;
using cli::kExitFailure;
using cli::kExitOk;
using cli::kExitStopped;
using BadInput = cli::UsageError;
using cli::add_json_option;
using cli::JsonOutput;
using cli::kDds;
using cli::kDomain;
using cli::kLaw;
using cli::kName;
using cli::kParams;
using cli::kPreset;
using cli::kProfiles;
using cli::kQuiet;
using cli::kRate;
using cli::kRealtime;
using cli::kRig;
using cli::kTiming;
using cli::kTransport;

/// The common options' values, with the DDS meaning of --timing and --transport.
struct NodeOptions : cli::CommonOptions {
  Timing timing_mode() const { return timing_from_string(timing); }
  Transport transport_mode() const { return transport_from_string(transport); }
};

class Node {
 public:
  /// program: the name in messages ("qcar-road"); description: --help's first line.
  Node(std::string program, std::string description, unsigned which, NodeOptions defaults = {});
  Node(const Node&) = delete;
  Node& operator=(const Node&) = delete;

  CLI::App& app() { return app_; }
  NodeOptions& options() { return o_; }
  const NodeOptions& options() const { return o_; }
  const std::string& program() const { return program_; }

  /// Parses argv (--help: prints, exit 0; a usage error: message, exit 2),
  /// sets PR_SET_PDEATHSIG(SIGTERM), runs `prepare` (any exception: "PROGRAM:
  /// error: ...", exit 2), applies --rt-priority/--cpus (refused: exit 2), installs the stop handlers, loads the profile file
  /// (a missing or bad file: exit 2), runs `body` and returns the exit code
  /// (see the file comment).
  int run(int argc, char** argv, const std::function<void()>& prepare, const std::function<int()>& body);

  /// Prints "PROGRAM: " + line on stderr unless --quiet.
  void note(const std::string& line) const;

 private:
  std::string program_;
  unsigned which_;
  NodeOptions o_;
  CLI::App app_;
};

/// Maps an exception to an exit code and prints "program: error: what" on
/// stderr: BadInput, std::invalid_argument and CLI errors are 2, the rest 1.
int report_exception(const std::string& program, std::exception_ptr e);

/// --dead-after S and --stay of the processes that serve a plant (road,
/// controllers, recorder): how long a plant dropped on its lease may take to
/// come back, and whether to keep running once its run is over (plant_end.h).
void add_run_end_options(CLI::App& app, double& dead_after, bool& stay);

}  // namespace qcar::idl
