// Campaign files: parsing and validation (campaign.h, docs/campaign.md).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <toml.hpp>

#include "qcar/campaign/campaign.h"
#include "qcar/config/load.h"

namespace qcar::campaign {
namespace fs = std::filesystem;

std::string to_string(Command c) {
  switch (c) {
    case Command::Simulate: return "simulate";
    case Command::CompareLaws: return "compare-laws";
    case Command::Run: return "run";
    case Command::Diagnose: return "diagnose";
  }
  return "?";
}

std::string to_string(Design d) {
  switch (d) {
    case Design::Grid: return "grid";
    case Design::Lhs: return "lhs";
    case Design::MonteCarlo: return "monte-carlo";
  }
  return "?";
}

std::string format_value(const Value& v) {
  if (const auto* d = std::get_if<double>(&v)) return fmt::format("{}", *d);
  if (const auto* s = std::get_if<std::string>(&v)) return *s;
  return std::get<bool>(v) ? "true" : "false";
}

namespace {

// Reports against the campaign file with the line of the offending value.
struct Where {
  std::string origin;
  [[noreturn]] void fail(const toml::value& at, const std::string& key, const std::string& what) const {
    fail_at(static_cast<int>(at.location().line()), key, what);
  }
  [[noreturn]] void fail_at(int line, const std::string& key, const std::string& what) const {
    if (line > 0) throw CampaignError(fmt::format("{}:{}: {}: {}", origin, line, key, what));
    throw CampaignError(fmt::format("{}: {}: {}", origin, key, what));
  }
};

std::string type_name(const toml::value& v) {
  std::ostringstream os;
  os << v.type();
  return os.str();
}

std::string get_string(const Where& w, const toml::value& v, const std::string& key) {
  if (!v.is_string()) w.fail(v, key, fmt::format("expected a string, got {}", type_name(v)));
  return v.as_string().str;
}

double get_number(const Where& w, const toml::value& v, const std::string& key) {
  double x = 0;
  if (v.is_floating()) x = v.as_floating();
  else if (v.is_integer()) x = static_cast<double>(v.as_integer());
  else w.fail(v, key, fmt::format("expected a number, got {}", type_name(v)));
  if (!std::isfinite(x)) w.fail(v, key, "value is not finite");
  return x;
}

std::int64_t get_count(const Where& w, const toml::value& v, const std::string& key, std::int64_t lo) {
  if (!v.is_integer()) w.fail(v, key, fmt::format("expected an integer, got {}", type_name(v)));
  const auto n = v.as_integer();
  if (n < lo) w.fail(v, key, fmt::format("must be >= {} (got {})", lo, n));
  return n;
}

std::vector<std::string> get_strings(const Where& w, const toml::value& v, const std::string& key) {
  if (!v.is_array()) w.fail(v, key, fmt::format("expected an array of strings, got {}", type_name(v)));
  std::vector<std::string> out;
  for (const auto& e : v.as_array()) out.push_back(get_string(w, e, key));
  return out;
}

Value get_value(const Where& w, const toml::value& v, const std::string& key) {
  if (v.is_string()) return v.as_string().str;
  if (v.is_boolean()) return v.as_boolean();
  if (v.is_floating() || v.is_integer()) return get_number(w, v, key);
  w.fail(v, key, fmt::format("expected a number, a string or a boolean, got {}", type_name(v)));
}

std::string resolve(const std::string& dir, const std::string& p) {
  if (p.empty()) return p;
  fs::path path(p);
  if (path.is_relative()) path = fs::path(dir) / path;
  return path.lexically_normal().string();
}

// Lines "key = value" of a parameter file in to_toml's layout, by table.
struct Layout {
  std::set<std::string> keys;  // "passive.body_mass"
  std::map<std::string, std::string> values;  // the reference text of each value
};

const Layout& reference_layout() {
  static const Layout layout = [] {
    Layout l;
    std::istringstream in(config::to_toml(config::reference_params()));
    std::string line, table;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      if (line[0] == '[') {
        table = line.substr(1, line.find(']') - 1);
        continue;
      }
      const auto eq = line.find(" = ");
      if (eq == std::string::npos) continue;
      const std::string key = table + "." + line.substr(0, eq);
      l.keys.insert(key);
      l.values[key] = line.substr(eq + 3);
    }
    return l;
  }();
  return layout;
}

Target target_of(const std::string& key) {
  if (key == "road") return Target::Road;
  if (key == "road.class") return Target::RoadClass;
  if (key == "road.speed_kmh") return Target::RoadSpeed;
  if (key == "road.seed") return Target::RoadSeed;
  if (key == "law") return Target::Law;
  if (key == "law_config") return Target::LawConfig;
  if (key == "mode") return Target::Mode;
  if (key == "duration") return Target::Duration;
  if (key == "recording") return Target::Recording;
  return Target::Param;  // "rate" too: simulation.control_rate
}

bool is_factor_spec(const toml::value& v) {
  if (v.is_array()) return true;
  if (!v.is_table()) return false;
  for (const char* k : {"values", "distribution", "min", "max", "mean", "sd", "levels"})
    if (v.contains(k)) return true;
  return false;
}

Distribution parse_distribution(const Where& w, const toml::value& v, const std::string& key, Design design) {
  Distribution d;
  if (v.is_array()) {
    for (const auto& e : v.as_array()) d.values.push_back(get_value(w, e, key));
    if (d.values.empty()) w.fail(v, key, "an empty list of values");
    return d;
  }
  const std::set<std::string> allowed{"values", "distribution", "min", "max", "mean", "sd", "levels"};
  for (const auto& [k, e] : v.as_table())
    if (!allowed.count(k))
      w.fail(e, key + "." + k, "unknown key (a factor has values, or distribution with min/max/mean/sd, or min/max/levels)");
  std::string kind = "list";
  if (v.contains("distribution")) kind = get_string(w, v.at("distribution"), key + ".distribution");
  else if (!v.contains("values")) kind = v.contains("levels") ? "levels" : "uniform";
  const auto num = [&](const char* k) { return get_number(w, v.at(k), key + "." + k); };
  const auto need = [&](const char* k) {
    if (!v.contains(k)) w.fail(v, key, fmt::format("distribution '{}' needs '{}'", kind, k));
  };
  const auto forbid = [&](std::initializer_list<const char*> ks) {
    for (const char* k : ks)
      if (v.contains(k)) w.fail(v.at(k), key + "." + k, fmt::format("not a key of distribution '{}'", kind));
  };
  if (kind == "list") {
    need("values");
    forbid({"min", "max", "mean", "sd", "levels"});
    const auto& vals = v.at("values");
    if (!vals.is_array()) w.fail(vals, key + ".values", fmt::format("expected an array, got {}", type_name(vals)));
    for (const auto& e : vals.as_array()) d.values.push_back(get_value(w, e, key + ".values"));
    if (d.values.empty()) w.fail(vals, key + ".values", "an empty list of values");
  } else if (kind == "levels") {
    need("min");
    need("max");
    forbid({"values", "mean", "sd"});
    const double lo = num("min"), hi = num("max");
    const auto n = get_count(w, v.at("levels"), key + ".levels", 2);
    if (!(hi > lo)) w.fail(v.at("max"), key + ".max", "must be > min");
    for (std::int64_t i = 0; i < n; ++i) d.values.push_back(lo + (hi - lo) * static_cast<double>(i) / static_cast<double>(n - 1));
  } else if (kind == "uniform") {
    need("min");
    need("max");
    forbid({"values", "mean", "sd", "levels"});
    d.kind = Distribution::Kind::Uniform;
    d.min = num("min");
    d.max = num("max");
    if (!(d.max > d.min)) w.fail(v.at("max"), key + ".max", "must be > min");
  } else if (kind == "normal") {
    need("mean");
    need("sd");
    forbid({"values", "levels"});
    d.kind = Distribution::Kind::Normal;
    d.mean = num("mean");
    d.sd = num("sd");
    if (!(d.sd > 0)) w.fail(v.at("sd"), key + ".sd", "must be > 0");
    if (v.contains("min") != v.contains("max")) w.fail(v, key, "a bounded normal needs both 'min' and 'max'");
    if (v.contains("min")) {
      d.bounded = true;
      d.min = num("min");
      d.max = num("max");
      if (!(d.max > d.min)) w.fail(v.at("max"), key + ".max", "must be > min");
      if (d.mean < d.min || d.mean > d.max) w.fail(v.at("mean"), key + ".mean", "must lie within [min, max]");
    }
  } else {
    w.fail(v.at("distribution"), key + ".distribution",
           fmt::format("unknown distribution '{}' (uniform | normal | list)", kind));
  }
  if (design == Design::Grid && d.kind != Distribution::Kind::List)
    w.fail(v, key, fmt::format("a grid needs values (a list, or min/max/levels), not a '{}' distribution", kind));
  return d;
}

void collect_factors(const Where& w, const toml::value& table, const std::string& prefix, Design design,
                     std::vector<Factor>& out) {
  for (const auto& [k, v] : table.as_table()) {
    const std::string key = prefix.empty() ? k : prefix + "." + k;
    if (is_factor_spec(v)) {
      Factor f;
      f.key = key;
      f.target = target_of(key);
      f.line = static_cast<int>(v.location().line());
      f.dist = parse_distribution(w, v, "factors." + key, design);
      out.push_back(std::move(f));
    } else if (v.is_table()) {
      collect_factors(w, v, key, design, out);
    } else {
      w.fail(v, "factors." + key, "expected a factor (a list of values, or a table with values or a distribution)");
    }
  }
}

void check_factor(const Where& w, const Campaign& c, const Factor& f) {
  const std::string key = "factors." + f.key;
  const auto fail = [&](const std::string& what) { w.fail_at(f.line, key, what); };
  const auto strings_only = [&] {
    for (const auto& v : f.dist.values)
      if (!std::holds_alternative<std::string>(v)) fail("expected strings");
    if (f.dist.kind != Distribution::Kind::List) fail("a list of strings, not a numeric distribution");
  };
  const auto numbers_only = [&] {
    for (const auto& v : f.dist.values)
      if (!std::holds_alternative<double>(v)) fail("expected numbers");
  };
  switch (f.target) {
    case Target::Param: {
      const auto& layout = reference_layout();
      if (f.key != "rate" && !layout.keys.count(f.key)) {
        // Keys beyond the written layout still reach the loader, which refuses unknown ones.
        const auto dot = f.key.rfind('.');
        if (dot == std::string::npos)
          fail("unknown factor (a parameter key section.key, or road, road.class, road.speed_kmh, road.seed, law, "
               "law_config, mode, duration, recording)");
        bool table_known = false;
        const std::string table = f.key.substr(0, dot) + ".";
        for (const auto& k : layout.keys) table_known = table_known || k.rfind(table, 0) == 0;
        if (!table_known) fail(fmt::format("unknown parameter key: no table [{}] in the parameter file (docs/parameters.md)", f.key.substr(0, dot)));
        // A key the loader reads but to_toml does not write: the loader's own verdict on it.
        const bool text = !f.dist.values.empty() && std::holds_alternative<std::string>(f.dist.values[0]);
        try {
          config::parse_params_overlay(
              fmt::format("[{}]\n{} = {}\n", f.key.substr(0, dot), f.key.substr(dot + 1), text ? "\"\"" : "0"), "factor");
        } catch (const config::ConfigError& e) {
          if (std::string(e.what()).find("unknown key") != std::string::npos)
            fail("unknown parameter key (not a key of the parameter file; docs/parameters.md)");
        }
      }
      break;
    }
    case Target::Road:
    case Target::Law:
    case Target::LawConfig:
    case Target::Mode:
    case Target::Recording: strings_only(); break;
    case Target::RoadClass:
      strings_only();
      for (const auto& v : f.dist.values) {
        const auto& s = std::get<std::string>(v);
        if (s.size() != 1 || s[0] < 'A' || s[0] > 'E') fail(fmt::format("ISO 8608 class '{}': expected A..E", s));
      }
      break;
    case Target::RoadSpeed:
    case Target::RoadSeed:
    case Target::Duration: numbers_only(); break;
  }
  const bool sim = c.command == Command::Simulate;
  switch (f.target) {
    case Target::Law:
    case Target::LawConfig:
      if (!sim) fail(fmt::format("not a factor of a '{}' campaign (law and law_config vary in simulate campaigns)", to_string(c.command)));
      break;
    case Target::Recording:
      if (c.command != Command::Diagnose) fail("recording is a factor of diagnose campaigns only");
      break;
    case Target::Road:
    case Target::RoadClass:
    case Target::RoadSpeed:
    case Target::RoadSeed:
    case Target::Duration:
    case Target::Mode:
      if (c.command == Command::Diagnose) fail("a diagnose campaign varies recordings and parameters only");
      if (f.target == Target::Mode && c.command == Command::CompareLaws) fail("compare-laws runs the active rig only");
      break;
    case Target::Param: break;
  }
}

void check_keys(const Where& w, const toml::value& table, const std::string& section, const std::set<std::string>& known) {
  for (const auto& [k, v] : table.as_table())
    if (!known.count(k)) w.fail(v, section + "." + k, "unknown key");
}

}  // namespace

std::vector<std::string> available_figures(const Campaign& c) {
  static const std::vector<std::string> law_figures{"ab_rms",        "aw_rms",        "aw_crest",        "vdv",
                                                    "travel_max",    "travel_rms",    "tyre_load_max",   "tyre_load_rms",
                                                    "tyre_load_ratio", "ua_max"};
  switch (c.command) {
    case Command::Simulate: return law_figures;
    case Command::CompareLaws: {
      std::vector<std::string> out;
      for (const auto& l : c.laws)
        for (const auto& f : law_figures) out.push_back(l + "." + f);
      return out;
    }
    case Command::Run:
      return {"ab_rms", "ab_max", "travel_max", "travel_rms", "tyre_defl_rms", "ua_max", "fallback_periods",
              "late_commands", "missing_commands"};
    case Command::Diagnose: return {"verdict", "causes", "gain_pct", "rms_over_noise_max"};
  }
  return {};
}

Campaign parse_campaign(const std::string& text, const std::string& origin, const std::string& dir) {
  toml::value doc;
  try {
    std::istringstream in(text);
    doc = toml::parse(in, origin);
  } catch (const std::exception& e) {
    throw CampaignError(fmt::format("{}: not valid TOML: {}", origin, e.what()));
  }
  const Where w{origin};
  Campaign c;
  c.dir = dir;
  c.file = origin;
  check_keys(w, doc, "", {"campaign", "base", "factors"});
  if (!doc.contains("campaign") || !doc.at("campaign").is_table())
    throw CampaignError(fmt::format("{}: [campaign] table missing (command, design, out)", origin));
  const auto& cam = doc.at("campaign");
  check_keys(w, cam, "campaign", {"name", "command", "design", "samples", "seed", "out", "figures"});
  c.name = cam.contains("name") ? get_string(w, cam.at("name"), "campaign.name") : fs::path(origin).stem().string();
  const std::string cmd = cam.contains("command") ? get_string(w, cam.at("command"), "campaign.command") : "simulate";
  if (cmd == "simulate") c.command = Command::Simulate;
  else if (cmd == "compare-laws") c.command = Command::CompareLaws;
  else if (cmd == "run") c.command = Command::Run;
  else if (cmd == "diagnose") c.command = Command::Diagnose;
  else w.fail(cam.at("command"), "campaign.command", fmt::format("'{}': expected simulate | compare-laws | run | diagnose", cmd));
  const std::string design = cam.contains("design") ? get_string(w, cam.at("design"), "campaign.design") : "grid";
  if (design == "grid") c.design = Design::Grid;
  else if (design == "lhs") c.design = Design::Lhs;
  else if (design == "monte-carlo") c.design = Design::MonteCarlo;
  else w.fail(cam.at("design"), "campaign.design", fmt::format("'{}': expected grid | lhs | monte-carlo", design));
  if (c.design == Design::Grid) {
    if (cam.contains("samples")) w.fail(cam.at("samples"), "campaign.samples", "a grid's size is its factors' levels (samples is for lhs and monte-carlo)");
  } else {
    if (!cam.contains("samples")) w.fail(cam, "campaign.samples", fmt::format("a {} design needs samples", design));
    c.samples = static_cast<std::size_t>(get_count(w, cam.at("samples"), "campaign.samples", 1));
  }
  if (cam.contains("seed")) c.seed = static_cast<std::uint64_t>(get_count(w, cam.at("seed"), "campaign.seed", 0));
  c.out = resolve(dir, cam.contains("out") ? get_string(w, cam.at("out"), "campaign.out") : c.name + ".out");

  if (doc.contains("base")) {
    const auto& b = doc.at("base");
    if (!b.is_table()) w.fail(b, "base", "expected a table");
    check_keys(w, b, "base", {"params", "preset", "mode", "road", "law", "law_config", "laws", "duration", "scenario",
                              "timing", "recording", "only"});
    const auto str = [&](const char* k, std::string& into) {
      if (b.contains(k)) into = get_string(w, b.at(k), std::string("base.") + k);
    };
    str("params", c.params);
    str("preset", c.preset);
    str("mode", c.mode);
    str("road", c.road);
    str("law", c.law);
    str("law_config", c.law_config);
    str("scenario", c.scenario);
    str("timing", c.timing);
    str("recording", c.recording);
    c.mode_set = b.contains("mode");
    c.road_set = b.contains("road");
    c.timing_set = b.contains("timing");
    if (b.contains("laws")) c.laws = get_strings(w, b.at("laws"), "base.laws");
    if (b.contains("only")) c.only = get_strings(w, b.at("only"), "base.only");
    if (b.contains("duration")) {
      c.duration = get_number(w, b.at("duration"), "base.duration");
      if (c.duration <= 0) w.fail(b.at("duration"), "base.duration", "must be > 0");
    }
    c.params = resolve(dir, c.params);
    c.law_config = resolve(dir, c.law_config);
    c.scenario = resolve(dir, c.scenario);
    c.recording = resolve(dir, c.recording);
    const auto only_for = [&](const char* k, bool ok, const char* cmds) {
      if (b.contains(k) && !ok) w.fail(b.at(k), std::string("base.") + k, fmt::format("an option of {} campaigns only", cmds));
    };
    only_for("laws", c.command == Command::CompareLaws, "compare-laws");
    only_for("law", c.command == Command::Simulate, "simulate");
    only_for("law_config", c.command == Command::Simulate, "simulate");
    only_for("scenario", c.command == Command::Run, "run");
    only_for("timing", c.command == Command::Run, "run");
    only_for("recording", c.command == Command::Diagnose, "diagnose");
    only_for("only", c.command == Command::Diagnose, "diagnose");
    if (c.preset != "table" && c.preset != "paper-design")
      w.fail(b.at("preset"), "base.preset", fmt::format("'{}': expected table | paper-design", c.preset));
    if (c.mode != "active" && c.mode != "passive")
      w.fail(b.at("mode"), "base.mode", fmt::format("'{}': expected passive | active", c.mode));
    if (c.timing != "lockstep" && c.timing != "realtime" && c.timing != "realtime_reliable")
      w.fail(b.at("timing"), "base.timing", fmt::format("'{}': expected lockstep | realtime | realtime_reliable", c.timing));
    if (!c.params.empty() && !fs::is_regular_file(c.params))
      w.fail(b.at("params"), "base.params", fmt::format("no such file '{}'", c.params));
    if (!c.scenario.empty() && !fs::is_regular_file(c.scenario))
      w.fail(b.at("scenario"), "base.scenario", fmt::format("no such file '{}'", c.scenario));
  }
  if (c.command == Command::CompareLaws && c.laws.empty()) c.laws = {"passive", "pa"};

  if (doc.contains("factors")) {
    const auto& f = doc.at("factors");
    if (!f.is_table()) w.fail(f, "factors", "expected a table");
    collect_factors(w, f, "", c.design, c.factors);
    std::sort(c.factors.begin(), c.factors.end(), [](const Factor& a, const Factor& b) {
      return a.line != b.line ? a.line < b.line : a.key < b.key;
    });
    for (const auto& factor : c.factors) {
      check_factor(w, c, factor);
      if (factor.target == Target::Mode) c.mode_set = true;
      if (factor.target == Target::Road || factor.target == Target::RoadClass || factor.target == Target::RoadSpeed ||
          factor.target == Target::RoadSeed)
        c.road_set = true;
    }
    std::set<std::string> seen;
    std::set<Target> road_parts;
    for (const auto& factor : c.factors) {
      if (factor.target != Target::Param) {
        if (road_parts.count(factor.target))
          throw CampaignError(fmt::format("{}:{}: factors.{}: given twice", origin, factor.line, factor.key));
        road_parts.insert(factor.target);
      }
      if (!seen.insert(factor.target == Target::Param ? factor.param_key() : "#" + factor.key).second)
        throw CampaignError(fmt::format("{}:{}: factors.{}: given twice", origin, factor.line, factor.key));
    }
    if (road_parts.count(Target::Road) &&
        (road_parts.count(Target::RoadClass) || road_parts.count(Target::RoadSpeed) || road_parts.count(Target::RoadSeed)))
      throw CampaignError(fmt::format("{}: factors: road and road.class/speed_kmh/seed together: vary either the whole "
                                      "road or its parts", origin));
  }
  if (c.command == Command::Diagnose && c.recording.empty() &&
      std::none_of(c.factors.begin(), c.factors.end(), [](const Factor& f) { return f.target == Target::Recording; }))
    throw CampaignError(fmt::format("{}: a diagnose campaign needs base.recording or a recording factor", origin));

  const auto all = available_figures(c);
  if (cam.contains("figures")) {
    c.figures = get_strings(w, cam.at("figures"), "campaign.figures");
    for (const auto& f : c.figures)
      if (std::find(all.begin(), all.end(), f) == all.end())
        w.fail(cam.at("figures"), "campaign.figures",
               fmt::format("unknown figure '{}' for a {} campaign (one of: {})", f, to_string(c.command), fmt::join(all, ", ")));
    if (c.figures.empty()) w.fail(cam.at("figures"), "campaign.figures", "an empty list");
  } else {
    c.figures = all;
  }
  return c;
}

Campaign load_campaign(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CampaignError(fmt::format("{}: cannot read the campaign file", path));
  std::stringstream ss;
  ss << in.rdbuf();
  const fs::path abs = fs::absolute(path).lexically_normal();
  Campaign c = parse_campaign(ss.str(), abs.string(), abs.parent_path().string());
  return c;
}

std::string result_path(const Campaign& c, const std::string& id) { return c.out + "/jobs/" + id + ".json"; }
std::string log_path(const Campaign& c, const std::string& id) { return c.out + "/logs/" + id + ".log"; }
std::string params_path(const Campaign& c, const std::string& id) { return c.out + "/params/" + id + ".toml"; }

}  // namespace qcar::campaign
