// Scenario files of `qcar run` (see scenario.h, docs/scenario.md).
#include "qcar/sim/scenario.h"

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <toml.hpp>

namespace qcar::sim {

namespace {

[[noreturn]] void fail(const std::string& origin, const std::string& key, const std::string& what) {
  throw ScenarioError(fmt::format("scenario {}: key '{}': {}", origin, key, what));
}

void check_keys(const toml::value& table, const std::set<std::string>& known, const std::string& prefix,
                const std::string& origin) {
  for (const auto& [k, v] : table.as_table()) {
    (void)v;
    if (!known.count(k)) {
      std::string list;
      for (const auto& n : known) list += (list.empty() ? "" : ", ") + n;
      fail(origin, prefix + k, "unknown key (known: " + list + ")");
    }
  }
}

double number(const toml::value& v, const std::string& key, const std::string& origin) {
  if (v.is_floating()) return v.as_floating();
  if (v.is_integer()) return static_cast<double>(v.as_integer());
  fail(origin, key, "must be a number");
}

std::string string(const toml::value& v, const std::string& key, const std::string& origin) {
  if (!v.is_string()) fail(origin, key, "must be a string");
  return v.as_string();
}

std::string one_of(const toml::value& v, const std::string& key, const std::string& origin,
                   const std::set<std::string>& allowed) {
  auto s = string(v, key, origin);
  if (!allowed.count(s)) {
    std::string list;
    for (const auto& n : allowed) list += (list.empty() ? "" : ", ") + n;
    fail(origin, key, fmt::format("'{}' is not one of {}", s, list));
  }
  return s;
}

double non_negative(const toml::value& v, const std::string& key, const std::string& origin, bool positive) {
  const double x = number(v, key, origin);
  if (!(positive ? x > 0 : x >= 0)) fail(origin, key, fmt::format("{} must be {}", x, positive ? "> 0" : ">= 0"));
  return x;
}

}  // namespace

Scenario default_scenario() { return Scenario{}; }

Scenario parse_scenario(const std::string& text, const std::string& origin) {
  toml::value root;
  try {
    std::istringstream in(text);
    root = toml::parse(in, origin);
  } catch (const std::exception& e) {
    throw ScenarioError(fmt::format("scenario {}: not valid TOML: {}", origin, e.what()));
  }
  Scenario sc;
  sc.origin = origin;
  check_keys(root, {"run", "road", "controller"}, "", origin);
  bool controllers_given = false;
  if (root.contains("run")) {
    const auto& run = root.at("run");
    if (!run.is_table()) fail(origin, "run", "must be a table");
    check_keys(run, {"name", "mode", "timing", "duration", "rate", "transport", "params", "preset", "timeout"}, "run.",
               origin);
    for (const auto& [k, v] : run.as_table()) {
      const std::string key = "run." + k;
      if (k == "name") sc.name = string(v, key, origin);
      else if (k == "mode") sc.mode = plant::mode_from_string(one_of(v, key, origin, {"active", "passive"}));
      else if (k == "timing") sc.timing = one_of(v, key, origin, {"lockstep", "realtime", "realtime_reliable"});
      else if (k == "duration") sc.duration = non_negative(v, key, origin, true);
      else if (k == "rate") sc.rate = non_negative(v, key, origin, true);
      else if (k == "transport") sc.transport = one_of(v, key, origin, {"shm", "udp", "datasharing"});
      else if (k == "params") sc.params_file = string(v, key, origin);
      else if (k == "preset") sc.preset = one_of(v, key, origin, {"table", "paper-design"});
      else if (k == "timeout") sc.timeout = non_negative(v, key, origin, true);
    }
  }
  if (root.contains("road")) {
    const auto& road = root.at("road");
    if (!road.is_table()) fail(origin, "road", "must be a table");
    check_keys(road, {"profile"}, "road.", origin);
    if (road.contains("profile")) {
      const auto s = string(road.at("profile"), "road.profile", origin);
      try {
        sc.road = road::RoadSpec::parse(s);
      } catch (const std::exception& e) {
        fail(origin, "road.profile", e.what());
      }
    }
  }
  if (root.contains("controller")) {
    const auto& list = root.at("controller");
    if (!list.is_array()) fail(origin, "controller", "must be an array of tables ([[controller]])");
    controllers_given = true;
    sc.controllers.clear();
    std::size_t i = 0;
    for (const auto& c : list.as_array()) {
      const std::string p = fmt::format("controller[{}].", i++);
      if (!c.is_table()) fail(origin, p.substr(0, p.size() - 1), "must be a table");
      check_keys(c, {"law", "strength", "start", "kill", "stop"}, p, origin);
      ControllerSpec cs;
      for (const auto& [k, v] : c.as_table()) {
        const std::string key = p + k;
        if (k == "law") cs.law = one_of(v, key, origin, {"pa", "passive"});
        else if (k == "strength") {
          if (!v.is_integer() || v.as_integer() < 0 || v.as_integer() > 1000000)
            fail(origin, key, "must be an integer in [0, 1000000]");
          cs.strength = static_cast<std::uint32_t>(v.as_integer());
        } else if (k == "start") cs.start = non_negative(v, key, origin, false);
        else if (k == "kill") cs.kill = non_negative(v, key, origin, false);
        else if (k == "stop") cs.stop = non_negative(v, key, origin, false);
      }
      sc.controllers.push_back(cs);
    }
  }
  if (!controllers_given && sc.mode == plant::Mode::Passive) sc.controllers = {ControllerSpec{"passive"}};
  if (sc.controllers.empty() && sc.timing == "lockstep")
    fail(origin, "controller", "a lockstep run needs at least one controller (the plant waits for its commands)");
  return sc;
}

Scenario load_scenario_file(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw ScenarioError(fmt::format("scenario {}: cannot open the file", path));
  std::stringstream ss;
  ss << f.rdbuf();
  Scenario sc = parse_scenario(ss.str(), path);
  if (!sc.params_file.empty() && std::filesystem::path(sc.params_file).is_relative())
    sc.params_file = (std::filesystem::path(path).parent_path() / sc.params_file).string();
  return sc;
}

}  // namespace qcar::sim
