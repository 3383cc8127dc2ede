// The design (grid, Latin hypercube, Monte Carlo) and each job's resolved
// case, validated before anything runs (campaign.h).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <sstream>

#include <fmt/format.h>

#include "qcar/campaign/campaign.h"
#include "qcar/config/load.h"
#include "qcar/config/provenance.h"
#include "qcar/controller/law.h"
#include "qcar/plant/rig.h"
#include "qcar/road/road.h"

namespace qcar::campaign {
namespace fs = std::filesystem;
namespace {

// Portable uniform draws in [0, 1): the top 53 bits of mt19937_64 (the
// standard fixes its sequence; std::uniform_real_distribution is not).
struct Draws {
  explicit Draws(std::uint64_t seed) : g(seed) {}
  double u() { return static_cast<double>(g() >> 11) * 0x1.0p-53; }
  std::mt19937_64 g;
};

double normal_cdf(double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); }

// Inverse of the standard normal CDF: Acklam's rational approximation, then
// two Newton steps on erfc (|error| at the level of double rounding).
double normal_quantile(double p) {
  p = std::clamp(p, 1e-300, 1 - 1e-16);
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02, -2.759285104469687e+02,
                             1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01,  -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                             -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                             3.754408661907416e+00};
  double x;
  if (p < 0.02425) {
    const double q = std::sqrt(-2 * std::log(p));
    x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  } else if (p > 1 - 0.02425) {
    const double q = std::sqrt(-2 * std::log(1 - p));
    x = -(((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  } else {
    const double q = p - 0.5, r = q * q;
    x = (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
        (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
  }
  for (int i = 0; i < 2; ++i) {
    const double e = normal_cdf(x) - p;
    x -= e * std::sqrt(2 * M_PI) * std::exp(x * x / 2);
  }
  return x;
}

// A factor's value at a probability u in [0, 1).
Value at_probability(const Distribution& d, double u) {
  switch (d.kind) {
    case Distribution::Kind::List: {
      const auto n = d.values.size();
      return d.values[std::min(n - 1, static_cast<std::size_t>(u * static_cast<double>(n)))];
    }
    case Distribution::Kind::Uniform: return d.min + (d.max - d.min) * u;
    case Distribution::Kind::Normal: {
      double p = u;
      if (d.bounded) {
        const double lo = normal_cdf((d.min - d.mean) / d.sd), hi = normal_cdf((d.max - d.mean) / d.sd);
        p = lo + u * (hi - lo);
      }
      const double x = d.mean + d.sd * normal_quantile(p);
      return d.bounded ? std::clamp(x, d.min, d.max) : x;
    }
  }
  return 0.0;
}

std::vector<std::vector<Value>> design_points(const Campaign& c) {
  std::vector<std::vector<Value>> pts;
  const auto nf = c.factors.size();
  if (c.design == Design::Grid) {
    std::size_t n = 1;
    for (const auto& f : c.factors) {
      n *= f.dist.values.size();
      if (n > 1000000) throw CampaignError(fmt::format("{}: the grid has more than 10^6 jobs", c.file));
    }
    for (std::size_t i = 0; i < n; ++i) {  // the first factor varies slowest
      std::vector<Value> p(nf);
      std::size_t rest = i;
      for (std::size_t j = nf; j-- > 0;) {
        const auto k = c.factors[j].dist.values.size();
        p[j] = c.factors[j].dist.values[rest % k];
        rest /= k;
      }
      pts.push_back(std::move(p));
    }
    return pts;
  }
  const std::size_t n = c.samples;
  Draws r(c.seed);
  if (c.design == Design::MonteCarlo) {
    for (std::size_t i = 0; i < n; ++i) {
      std::vector<Value> p;
      for (const auto& f : c.factors) p.push_back(at_probability(f.dist, r.u()));
      pts.push_back(std::move(p));
    }
    return pts;
  }
  // Latin hypercube: one stratum of 1/n per sample and factor, strata shuffled per factor.
  std::vector<std::vector<std::size_t>> perm(nf);
  for (auto& pm : perm) {
    pm.resize(n);
    for (std::size_t i = 0; i < n; ++i) pm[i] = i;
    for (std::size_t i = n; i-- > 1;) std::swap(pm[i], pm[std::min(i, static_cast<std::size_t>(r.u() * static_cast<double>(i + 1)))]);
  }
  for (std::size_t i = 0; i < n; ++i) {
    std::vector<Value> p;
    for (std::size_t j = 0; j < nf; ++j)
      p.push_back(at_probability(c.factors[j].dist, (static_cast<double>(perm[j][i]) + r.u()) / static_cast<double>(n)));
    pts.push_back(std::move(p));
  }
  return pts;
}

// A path of the campaign file: relative to its folder ("" stays "").
std::string in_dir(const Campaign& c, const std::string& p) {
  if (p.empty()) return p;
  fs::path path(p);
  if (path.is_relative()) path = fs::path(c.dir) / path;
  return path.lexically_normal().string();
}

// TOML text of a factor's value.
std::string toml_value(const Value& v) {
  if (const auto* d = std::get_if<double>(&v)) {
    std::string s = fmt::format("{}", *d);
    if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
    return s;
  }
  if (const auto* s = std::get_if<std::string>(&v)) {
    std::string q = "\"";
    for (char ch : *s) {
      if (ch == '"' || ch == '\\') q += '\\';
      q += ch;
    }
    return q + "\"";
  }
  return std::get<bool>(v) ? "true" : "false";
}

// Sets "table.key = value" in a parameter file in to_toml's layout: the
// line replaced when there, else added to its table (the loader judges it).
void set_param(std::string& text, const std::string& key, const std::string& value) {
  const auto dot = key.rfind('.');
  const std::string table = key.substr(0, dot), name = key.substr(dot + 1);
  std::istringstream in(text);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  std::string current;
  std::size_t table_end = std::string::npos;
  bool done = false;
  for (std::size_t i = 0; i < lines.size() && !done; ++i) {
    const auto& l = lines[i];
    if (!l.empty() && l[0] == '[') {
      if (current == table) table_end = i;
      current = l.substr(1, l.find(']') - 1);
      continue;
    }
    if (current == table && l.rfind(name + " = ", 0) == 0) {
      lines[i] = name + " = " + value;
      done = true;
    }
  }
  if (!done) {
    if (current == table && table_end == std::string::npos) table_end = lines.size();
    if (table_end == std::string::npos) {
      lines.push_back("");
      lines.push_back("[" + table + "]");
      table_end = lines.size();
    }
    lines.insert(lines.begin() + static_cast<std::ptrdiff_t>(table_end), name + " = " + value);
  }
  text.clear();
  for (const auto& l : lines) text += l + "\n";
}

}  // namespace

std::vector<Job> make_jobs(const Campaign& c, bool check_laws, const std::set<std::string>* resolve_only) {
  config::Params base;
  try {
    base = c.params.empty() ? config::reference_params() : config::load_params_file(c.params);
  } catch (const config::ConfigError& e) {
    throw CampaignError(fmt::format("{}: base.params: {}", c.file, e.what()));
  }
  const std::string base_text = config::to_toml(base);
  const auto pts = design_points(c);
  const int width = std::max<int>(4, static_cast<int>(std::to_string(pts.size()).size()));
  std::vector<Job> jobs;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    Job j;
    j.index = i;
    j.id = fmt::format("job-{:0{}}", i + 1, width);
    j.mode = c.mode;
    j.road = c.road;
    j.law = c.law;
    j.law_config = c.law_config;
    j.recording = c.recording;
    j.duration = c.duration;
    std::string text = base_text;
    road::RoadSpec road;
    const auto where = [&](const Factor& f) { return fmt::format("{}:{}: factors.{} (job {})", c.file, f.line, f.key, j.id); };
    try {
      road = road::RoadSpec::parse(c.road);
    } catch (const std::invalid_argument& e) {
      throw CampaignError(fmt::format("{}: base.road: {}", c.file, e.what()));
    }
    for (std::size_t k = 0; k < c.factors.size(); ++k) {
      const Factor& f = c.factors[k];
      Value v = pts[i][k];
      if (f.target == Target::RoadSeed) v = std::round(std::get<double>(v));
      j.factors.emplace_back(f.key, v);
      switch (f.target) {
        case Target::Param: set_param(text, f.param_key(), toml_value(v)); break;
        case Target::Road:
          try {
            road = road::RoadSpec::parse(std::get<std::string>(v));
          } catch (const std::invalid_argument& e) {
            throw CampaignError(fmt::format("{}: {}", where(f), e.what()));
          }
          break;
        case Target::RoadClass:
          road.kind = road::RoadSpec::Kind::Iso;
          road.iso_class = std::get<std::string>(v)[0];
          break;
        case Target::RoadSpeed: {
          const double s = std::get<double>(v);
          if (!(s > 0)) throw CampaignError(fmt::format("{}: speed {} km/h: must be > 0", where(f), s));
          road.kind = road::RoadSpec::Kind::Iso;
          road.speed_kmh = s;
          break;
        }
        case Target::RoadSeed: {
          const double s = std::get<double>(v);
          if (s < 0) throw CampaignError(fmt::format("{}: seed {}: must be >= 0", where(f), s));
          road.kind = road::RoadSpec::Kind::Iso;
          road.seed = static_cast<std::uint64_t>(s);
          break;
        }
        case Target::Law: j.law = std::get<std::string>(v); break;
        case Target::LawConfig: j.law_config = in_dir(c, std::get<std::string>(v)); break;
        case Target::Mode: j.mode = std::get<std::string>(v); break;
        case Target::Duration: j.duration = std::get<double>(v); break;
        case Target::Recording: j.recording = in_dir(c, std::get<std::string>(v)); break;
      }
      if (f.target == Target::Mode && j.mode != "active" && j.mode != "passive")
        throw CampaignError(fmt::format("{}: '{}': expected passive | active", where(f), j.mode));
      if (f.target == Target::Duration && !(j.duration > 0))
        throw CampaignError(fmt::format("{}: {}: must be > 0", where(f), j.duration));
      if (f.target == Target::Recording && !fs::is_regular_file(j.recording))
        throw CampaignError(fmt::format("{}: no such file '{}'", where(f), j.recording));
    }
    j.road = road.to_string();
    if (c.command == Command::Simulate && j.law.empty()) j.law = j.mode == "active" ? "pa" : "passive";
    if (resolve_only && !resolve_only->count(j.id)) {
      jobs.push_back(std::move(j));
      continue;
    }
    config::Params params;
    try {
      params = config::apply_preset(config::parse_params_overlay(text, j.id + " parameters"), config::preset_from_string(c.preset));
    } catch (const config::ConfigError& e) {
      // Name the factor the loader complains about when one is a parameter key it names.
      std::string msg = e.what();
      for (const auto& f : c.factors)
        if (f.target == Target::Param) {
          const std::string pk = f.param_key();
          const auto dot = pk.rfind('.');
          if (msg.find("[" + pk.substr(0, dot) + "] " + pk.substr(dot + 1) + ":") != std::string::npos)
            throw CampaignError(fmt::format("{}: {}", where(f), msg));
        }
      throw CampaignError(fmt::format("{}: job {}: {}", c.file, j.id, msg));
    }
    j.params_toml = text;
    j.params_hash = config::params_hash(params);
    if (c.command == Command::Diagnose && !fs::is_regular_file(j.recording))
      throw CampaignError(fmt::format("{}: base.recording: no such file '{}'", c.file, j.recording));
    if (check_laws && (c.command == Command::Simulate || c.command == Command::CompareLaws)) {
      std::vector<std::string> laws;
      if (c.command == Command::CompareLaws) laws = c.laws;
      else laws = {controller::law_spec(j.law, j.law_config)};
      // Named at the law factor's line when a factor chose it.
      std::string at = fmt::format("{}: job {}", c.file, j.id);
      for (const auto& f : c.factors)
        if (f.target == Target::Law || f.target == Target::LawConfig) at = where(f);
      for (const auto& l : laws) {  // every law builds before any job runs
        const auto [name, cfg] = controller::split_law_spec(l);
        if (auto why = controller::law_name_error(name); !why.empty())
          throw CampaignError(fmt::format("{}: law '{}': {}", at, l, why));
        try {
          controller::make_law(name, params, cfg);
        } catch (const std::exception& e) {
          throw CampaignError(fmt::format("{}: law '{}': {}", at, l, e.what()));
        }
      }
    }
    jobs.push_back(std::move(j));
  }
  return jobs;
}

std::string shell_join(const std::vector<std::string>& argv) {
  std::string out;
  for (const auto& a : argv) {
    if (!out.empty()) out += ' ';
    const bool plain = !a.empty() && a.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_./:=@+,%") == std::string::npos;
    if (plain) {
      out += a;
      continue;
    }
    out += '\'';
    for (char ch : a) {
      if (ch == '\'') out += "'\\''";
      else out += ch;
    }
    out += '\'';
  }
  return out;
}

std::vector<std::string> job_command(const Campaign& c, const Job& j, const std::string& qcar) {
  std::vector<std::string> a{qcar};
  const std::string params = params_path(c, j.id);
  const auto dur = [&] {
    if (j.duration > 0) a.insert(a.end(), {"--duration", fmt::format("{}", j.duration)});
  };
  switch (c.command) {
    case Command::Simulate:
      a.insert(a.end(), {"simulate", "--mode", j.mode, "--controller", j.law});
      if (!j.law_config.empty()) a.insert(a.end(), {"--law-config", j.law_config});
      a.insert(a.end(), {"--road", j.road, "--params", params, "--preset", c.preset});
      dur();
      a.push_back("--json");
      break;
    case Command::CompareLaws:
      a.push_back("compare-laws");
      for (const auto& l : c.laws) a.insert(a.end(), {"--law", l});
      a.insert(a.end(), {"--road", j.road, "--params", params, "--preset", c.preset});
      dur();
      a.push_back("--json");
      break;
    case Command::Run:
      a.push_back("run");
      if (!c.scenario.empty()) a.push_back(c.scenario);
      a.insert(a.end(), {"--params", params, "--preset", c.preset});
      if (c.mode_set) a.insert(a.end(), {"--mode", j.mode});
      if (c.road_set) a.insert(a.end(), {"--road", j.road});
      if (c.timing_set) a.insert(a.end(), {"--timing", c.timing});
      dur();
      a.insert(a.end(), {"--quiet", "--json"});
      break;
    case Command::Diagnose:
      // The baseline: the recording's own parameter set unless the campaign sets one.
      a.insert(a.end(), {"diagnose", j.recording, "--quiet"});
      if (!c.params.empty() || std::any_of(c.factors.begin(), c.factors.end(), [](const Factor& f) { return f.target == Target::Param; }))
        a.insert(a.end(), {"--params", params});
      if (!c.only.empty()) {
        std::string o;
        for (const auto& s : c.only) o += (o.empty() ? "" : ",") + s;
        a.insert(a.end(), {"--only", o});
      }
      // To a file: `qcar diagnose --json` without one prints its text summary instead (CLI11 passes an empty value).
      a.insert(a.end(), {"--json", c.out + "/logs/" + j.id + ".json"});
      break;
  }
  return a;
}

}  // namespace qcar::campaign
