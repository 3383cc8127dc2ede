#pragma once
// qcar::campaign - parameter sweeps and Monte Carlo studies (docs/campaign.md).
//
// A campaign file (TOML) names a base case of one qcar command, the factors
// that vary (parameter keys, road class/speed/seed, law, mode, rate, ...),
// a design (full grid, Latin hypercube, Monte Carlo) and the figures to
// collect. load_campaign() refuses bad input naming the file, line and key;
// make_jobs() expands the design into jobs, each with its complete
// parameter set validated by qcar's own loader before anything runs.
#include <cstdint>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace qcar::campaign {

/// Bad campaign input (exit 2): "FILE:LINE: key: what".
class CampaignError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class Command { Simulate, CompareLaws, Run, Diagnose };
enum class Design { Grid, Lhs, MonteCarlo };

std::string to_string(Command c);
std::string to_string(Design d);

/// A factor's value: a number, a string or a boolean.
using Value = std::variant<double, std::string, bool>;

/// The text of a value as the job list, the CSV and a parameter file show it
/// (numbers shortest round-trip, strings as given).
std::string format_value(const Value& v);

struct Distribution {
  enum class Kind { List, Uniform, Normal } kind = Kind::List;
  std::vector<Value> values;  ///< List
  double min = 0, max = 0;    ///< Uniform; Normal's bounds when bounded
  double mean = 0, sd = 0;    ///< Normal
  bool bounded = false;       ///< Normal: truncated to [min, max]
};

/// What a factor changes.
enum class Target {
  Param,      ///< a parameter key "section.key" (any table of the parameter file, [effects] included)
  Road,       ///< the whole road spec ("step", "iso:D:100:7")
  RoadClass,  ///< ISO 8608 class A..E
  RoadSpeed,  ///< [km/h]
  RoadSeed,
  Law,        ///< a law spec (pa | passive | lqr | skyhook | groundhook | plugin:PATH.so)
  LawConfig,  ///< the law's config file
  Mode,       ///< passive | active
  Duration,   ///< [s]
  Recording,  ///< diagnose: the recording (CSV or MCAP)
};

struct Factor {
  std::string key;  ///< as written: "passive.body_mass", "road.class", "law", "rate"
  Target target = Target::Param;
  Distribution dist;
  int line = 0;     ///< where the campaign file defines it
  /// The parameter key a Param factor sets ("rate" is simulation.control_rate).
  std::string param_key() const { return key == "rate" ? "simulation.control_rate" : key; }
};

struct Campaign {
  std::string file;  ///< absolute path of the campaign file
  std::string dir;   ///< its folder (relative paths in it are relative to this)
  std::string name;
  Command command = Command::Simulate;
  Design design = Design::Grid;
  std::size_t samples = 0;  ///< lhs, monte-carlo
  std::uint64_t seed = 1;
  std::string out;          ///< absolute output folder
  std::vector<std::string> figures;  ///< what results.csv and the report show

  // [base]: the command's fixed options.
  std::string params;  ///< absolute path, or empty: the reference set
  std::string preset = "table";
  std::string mode = "active";
  std::string road = "step";
  std::string law;     ///< simulate, run: empty = pa when active, passive when passive
  std::string law_config;
  std::vector<std::string> laws;  ///< compare-laws
  double duration = 0;            ///< <= 0: the road's own
  std::string scenario;           ///< run: a scenario file (docs/scenario.md), may be empty
  std::string timing = "lockstep";  ///< run
  std::string recording;          ///< diagnose
  std::vector<std::string> only;  ///< diagnose --only

  std::vector<Factor> factors;    ///< in file order
  /// Which of mode, road, timing the file sets ([base] or a factor): a run
  /// job passes only those, so that its scenario's own stand otherwise.
  bool mode_set = false, road_set = false, timing_set = false;
};

/// Reads and validates a campaign file; throws CampaignError.
Campaign load_campaign(const std::string& path);
/// The same from text (`origin` names it; relative paths resolve against `dir`).
Campaign parse_campaign(const std::string& text, const std::string& origin, const std::string& dir);

/// Every figure a command can report, in the CSV's order.
std::vector<std::string> available_figures(const Campaign& c);

struct Job {
  std::string id;  ///< "job-0001"; ids order the results
  std::size_t index = 0;
  std::vector<std::pair<std::string, Value>> factors;  ///< key, value in factor order

  // The resolved case.
  std::string params_toml;  ///< the complete parameter file the job runs with
  std::string params_hash;
  std::string mode, road, law, law_config, recording;
  double duration = 0;
};

/// The design's jobs (deterministic for a given file), each validated: its
/// parameter set through qcar's loader, its road, law and mode. Throws
/// CampaignError naming the factor, its line and the job. `check_laws`
/// false skips building each job's law (a worker, after the plan checked
/// them); with `resolve_only`, the other jobs keep their id and factors only
/// (no parameter set: what status, report and a worker need of them).
std::vector<Job> make_jobs(const Campaign& c, bool check_laws = true, const std::set<std::string>* resolve_only = nullptr);

/// The folder layout under c.out.
std::string result_path(const Campaign& c, const std::string& id);   ///< jobs/ID.json
std::string log_path(const Campaign& c, const std::string& id);      ///< logs/ID.log
std::string params_path(const Campaign& c, const std::string& id);   ///< params/ID.toml

/// The one-case qcar command a job equals (what GNU parallel could run
/// instead); `qcar` is the executable's path.
std::vector<std::string> job_command(const Campaign& c, const Job& j, const std::string& qcar);

/// A shell-quoted command line.
std::string shell_join(const std::vector<std::string>& argv);

}  // namespace qcar::campaign
