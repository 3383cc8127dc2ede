#pragma once
// What every qcar tool's command line shares, with no DDS and no physics, so
// that every library with a command (the `qcar` subcommands, diagnose,
// recorder, hosts, security) and every executable (the node skeleton,
// qcar/idl/node.h) uses the same pieces:
//
//  * UsageError: bad input (usage, files, configs) - exit 2;
//  * the exit codes: 0 ok, 1 failure, 2 bad input, 130 stopped by a signal;
//  * the common options, one spelling and one meaning everywhere: --domain N,
//    --timing lockstep|realtime|realtime_reliable, --transport
//    shm|udp|datasharing, --profiles FILE, --params FILE, --preset
//    table|paper-design, --rate HZ, --rig N, --name NAME, --quiet, --law
//    LAW (--controller as its alias), --rt-priority N and --cpus LIST
//    (real-time set-up, qcar/cli/realtime.h), and --json [FILE];
//  * the parameter set named by --params/--preset (qcar/cli/params.h);
//  * atomic file output (temporary + rename: no partial output on failure).
#include <cstdint>
#include <stdexcept>
#include <string>

namespace CLI {
class App;
class Option;
}  // namespace CLI

namespace qcar::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitBadInput = 2;
inline constexpr int kExitStopped = 130;

/// Bad input (usage, a file, a config, a topic): exit 2.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The values of the common options (defaults as stated in --help).
struct CommonOptions {
  int domain = 0;
  std::string timing = "lockstep";
  std::string transport = "shm";
  std::string profiles;         ///< empty: $QCAR_PROFILES, then the shipped file
  std::string params;           ///< empty: the built-in reference set
  std::string preset = "table";
  double rate = 0;              ///< control rate [Hz]; 0: the parameter set's simulation.control_rate
  std::uint64_t rig = 0;
  std::string name;             ///< process / participant name; the default is the tool's
  bool quiet = false;
  std::string law = "pa";       ///< control law (docs/laws.md)
  int rt_priority = 0;          ///< SCHED_FIFO priority of the process; 0: off (qcar/cli/realtime.h)
  std::string cpus;             ///< CPU affinity list ("0", "0-1,3"); empty: unchanged
};

/// Which common options a tool offers (bit set).
enum CommonOption : unsigned {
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
  kLaw = 1u << 10,
  kRealtime = 1u << 11,  ///< --rt-priority N and --cpus LIST (every node skeleton has them)
  kDds = kDomain | kTiming | kTransport | kProfiles,  ///< every DDS node
};

/// Adds the common options in `which` to `app`, bound to `o`.
void add_common_options(CLI::App& app, CommonOptions& o, unsigned which);

/// The help text of --law (every law make_law knows).
extern const char* const kLawHelp;

/// `--json [FILE]`: JSON to FILE, or to stdout when no FILE is given.
struct JsonOutput {
  bool on = false;
  std::string file;  ///< empty: stdout
  /// Writes text (+ newline) to the file (atomically) or stdout; throws naming the file.
  void write(const std::string& text) const;
};

/// Adds `--json [FILE]` to any CLI11 app or subcommand.
CLI::Option* add_json_option(CLI::App& app, JsonOutput& out, const std::string& what = "the result");

/// Writes text to a file atomically (temporary + rename); throws naming the path.
void write_file_atomic(const std::string& path, const std::string& text);

/// The exit code a `qcar` subcommand asks for beyond 0/1/2 (e.g. 130).
void set_exit_code(int code);
int exit_code();

}  // namespace qcar::cli
