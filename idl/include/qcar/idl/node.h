#pragma once
// The node skeleton: what every qcar executable's main shares.
//
//  * the common options, with one name and one meaning everywhere
//    (docs/dds.md, "One CLI"): --domain N, --timing lockstep|realtime|
//    realtime_reliable, --transport shm|udp|datasharing, --profiles FILE,
//    --params FILE, --preset table|paper-design, --rate HZ (the control
//    rate), --rig N, --name NAME, --quiet, and --json [FILE];
//  * every --help states the default and the choices of each option;
//  * PR_SET_PDEATHSIG (a node never outlives the `qcar run` that started it),
//    SIGINT/SIGTERM stop handlers (idl::g_stop), the QoS profile file loaded
//    before the body runs;
//  * exit codes: 0 ok, 1 failure, 2 bad input (usage, files, configs, the
//    profile file), 130 stopped by a signal.
//
// A main:
//
//   int main(int argc, char** argv) {
//     qcar::idl::Node node("qcar-road", "qcar-road - road profile samples over Fast DDS",
//                          qcar::idl::kDds | qcar::idl::kParams | qcar::idl::kRate | qcar::idl::kRig | qcar::idl::kName,
//                          {.name = "road"});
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

#include "qcar/idl/dds.h"

namespace qcar::idl {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitBadInput = 2;
inline constexpr int kExitStopped = 130;

/// Bad input found while running (a file, a config, a topic): exit 2.
class BadInput : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The values of the common options (defaults as stated in --help).
struct NodeOptions {
  int domain = 0;
  std::string timing = "lockstep";
  std::string transport = "shm";
  std::string profiles;         ///< empty: $QCAR_PROFILES, then the shipped file
  std::string params;           ///< empty: the built-in reference set
  std::string preset = "table";
  double rate = 0;              ///< control rate [Hz]; 0: the parameter set's simulation.control_rate
  std::uint64_t rig = 0;
  std::string name;             ///< process / participant name; the default is the node's
  bool quiet = false;

  Timing timing_mode() const { return timing_from_string(timing); }
  Transport transport_mode() const { return transport_from_string(transport); }
};

/// Which common options a node offers (bit set).
enum NodeOption : unsigned {
  kDomain = 1u << 0,
  kTiming = 1u << 1,
  kTransport = 1u << 2,
  kProfiles = 1u << 3,
  kParams = 1u << 4,
  kPreset = 1u << 5,
  kRate = 1u << 6,
  kRig = 1u << 7,
  kName = 1u << 8,
  kQuiet = 1u << 9,
  kDds = kDomain | kTiming | kTransport | kProfiles,  ///< every DDS node
};

/// `--json [FILE]`: JSON to FILE, or to stdout when no FILE is given.
struct JsonOutput {
  bool on = false;
  std::string file;  ///< empty: stdout
  /// Writes text (+ newline) to the file (atomically: temporary + rename) or stdout; throws naming the file.
  void write(const std::string& text) const;
};

/// Adds `--json [FILE]` to any CLI11 app or subcommand (qcar's subcommands use it too).
CLI::Option* add_json_option(CLI::App& app, JsonOutput& out, const std::string& what = "the result");

/// Adds the common options in `which` to `app`, bound to `o` (for a `qcar`
/// subcommand that has some of them).
void add_common_options(CLI::App& app, NodeOptions& o, unsigned which);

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
  /// error: ...", exit 2), installs the stop handlers, loads the profile file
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

}  // namespace qcar::idl
