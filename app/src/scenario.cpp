// Scenario files of `qcar run` (see scenario.h, docs/scenario.md).
#include "qcar/app/scenario.h"

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <toml.hpp>

#include "qcar/cli/cli.h"
#include "qcar/cli/realtime.h"
#include "qcar/controller/law.h"
#include "qcar/idl/dds.h"
#include "qcar/idl/topics.h"

namespace qcar::app {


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

/// A CPU list (`cpus` keys): checked as --cpus checks it, the error naming the key.
std::string cpu_list(const toml::value& v, const std::string& key, const std::string& origin) {
  const auto s = string(v, key, origin);
  try {
    (void)cli::parse_cpu_list(s, "cpus");
  } catch (const cli::UsageError& e) {
    fail(origin, key, e.what());
  }
  return s;
}

}  // namespace

Scenario default_scenario() { return Scenario{}; }

const std::vector<std::string>& recordable_topics() {
  static const std::vector<std::string> topics = idl::topic_names();  // the topic registry
  return topics;
}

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
  check_keys(root, {"run", "road", "controller", "record", "plant", "bridge"}, "", origin);
  if (root.contains("plant")) {
    const auto& plant = root.at("plant");
    if (!plant.is_table()) fail(origin, "plant", "must be a table");
    check_keys(plant, {"backend", "cpus"}, "plant.", origin);
    if (plant.contains("backend")) sc.backend = one_of(plant.at("backend"), "plant.backend", origin, {"sim", "bridge"});
    if (plant.contains("cpus")) sc.plant_cpus = cpu_list(plant.at("cpus"), "plant.cpus", origin);
  }
  if (root.contains("bridge")) {
    const auto& b = root.at("bridge");
    if (!b.is_table()) fail(origin, "bridge", "must be a table");
    check_keys(b, {"rig", "params", "noise", "noise_seed", "watchdog", "cpus"}, "bridge.", origin);
    for (const auto& [k, v] : b.as_table()) {
      const std::string key = "bridge." + k;
      if (k == "rig") {
        sc.bridge.rig = string(v, key, origin);
        const auto colon = sc.bridge.rig.rfind(':');
        if (sc.bridge.rig != "emulator" && (colon == std::string::npos || colon == 0 || colon + 1 == sc.bridge.rig.size()))
          fail(origin, key, fmt::format("'{}' is neither \"emulator\" nor HOST:PORT", sc.bridge.rig));
      } else if (k == "params") {
        sc.bridge.params = string(v, key, origin);
      } else if (k == "noise") {
        sc.bridge.noise = non_negative(v, key, origin, false);
      } else if (k == "noise_seed") {
        if (!v.is_integer() || v.as_integer() < 0) fail(origin, key, "must be a non-negative integer");
        sc.bridge.noise_seed = static_cast<std::uint64_t>(v.as_integer());
      } else if (k == "watchdog") {
        if (!v.is_integer() || v.as_integer() < 1 || v.as_integer() > 100000) fail(origin, key, "must be an integer in [1, 100000]");
        sc.bridge.watchdog = static_cast<std::uint32_t>(v.as_integer());
      } else if (k == "cpus") {
        sc.bridge.cpus = cpu_list(v, key, origin);
      }
    }
    if (sc.backend != "bridge") fail(origin, "bridge", "needs [plant] backend = \"bridge\"");
  }
  bool controllers_given = false;
  if (root.contains("run")) {
    const auto& run = root.at("run");
    if (!run.is_table()) fail(origin, "run", "must be a table");
    check_keys(run, {"name", "mode", "timing", "duration", "rate", "transport", "params", "preset", "timeout",
                     "security", "hosts", "discovery", "live", "rt_priority"}, "run.",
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
      else if (k == "security") sc.security = string(v, key, origin);  // a keystore DIR (docs/security.md)
      else if (k == "hosts") sc.hosts = one_of(v, key, origin, {"none", "netns"});
      else if (k == "discovery") sc.discovery = one_of(v, key, origin, {"multicast", "peers", "server"});
      else if (k == "live") {
        if (!v.is_integer() || v.as_integer() < 0 || v.as_integer() > 65535) fail(origin, key, "must be a port in [0, 65535]");
        sc.live = static_cast<int>(v.as_integer());
      } else if (k == "rt_priority") {
        if (!v.is_integer() || v.as_integer() < 0 || v.as_integer() > 99)
          fail(origin, key, "must be an integer in [0, 99] (SCHED_FIFO priority; 0: off)");
        sc.rt_priority = static_cast<int>(v.as_integer());
      }
    }
  }
  if (root.contains("road")) {
    const auto& road = root.at("road");
    if (!road.is_table()) fail(origin, "road", "must be a table");
    check_keys(road, {"profile", "cpus"}, "road.", origin);
    if (road.contains("cpus")) sc.road_cpus = cpu_list(road.at("cpus"), "road.cpus", origin);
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
      check_keys(c, {"law", "law_config", "strength", "start", "kill", "stop", "cpus"}, p, origin);
      ControllerSpec cs;
      for (const auto& [k, v] : c.as_table()) {
        const std::string key = p + k;
        if (k == "law") {
          cs.law = string(v, key, origin);
          if (auto why = controller::law_name_error(cs.law); !why.empty()) fail(origin, key, why);
        } else if (k == "law_config") {
          cs.law_config = string(v, key, origin);
          if (cs.law_config.empty()) fail(origin, key, "must not be empty");
        } else if (k == "strength") {
          if (!v.is_integer() || v.as_integer() < 0 || v.as_integer() > 1000000)
            fail(origin, key, "must be an integer in [0, 1000000]");
          cs.strength = static_cast<std::uint32_t>(v.as_integer());
        } else if (k == "start") cs.start = non_negative(v, key, origin, false);
        else if (k == "kill") cs.kill = non_negative(v, key, origin, false);
        else if (k == "stop") cs.stop = non_negative(v, key, origin, false);
        else if (k == "cpus") cs.cpus = cpu_list(v, key, origin);
      }
      sc.controllers.push_back(cs);
    }
  }
  if (root.contains("record")) {
    const auto& rec = root.at("record");
    if (!rec.is_table()) fail(origin, "record", "must be a table");
    check_keys(rec, {"file", "topics", "chunk_ms"}, "record.", origin);
    sc.record.enabled = true;
    for (const auto& [k, v] : rec.as_table()) {
      const std::string key = "record." + k;
      if (k == "file") {
        sc.record.file = string(v, key, origin);
        if (sc.record.file.empty()) fail(origin, key, "must not be empty");
      } else if (k == "chunk_ms") {
        sc.record.chunk_ms = non_negative(v, key, origin, true);
      } else if (k == "topics") {
        if (!v.is_array()) fail(origin, key, "must be an array of topic names");
        std::set<std::string> known(recordable_topics().begin(), recordable_topics().end());
        for (const auto& t : v.as_array()) {
          const auto name = string(t, key, origin);
          if (!known.count(name)) {
            std::string list;
            for (const auto& n : recordable_topics()) list += (list.empty() ? "" : ", ") + n;
            fail(origin, key, fmt::format("unknown topic '{}' (known: {})", name, list));
          }
          sc.record.topics.push_back(name);
        }
        if (sc.record.topics.empty()) fail(origin, key, "must name at least one topic (omit the key for all)");
      }
    }
  }
  if (sc.discovery != "multicast" && sc.hosts != "netns")
    fail(origin, "run.discovery", "'" + sc.discovery + "' needs run.hosts = \"netns\" (the peers are the hosts)");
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
  if (!sc.bridge.params.empty() && std::filesystem::path(sc.bridge.params).is_relative())
    sc.bridge.params = (std::filesystem::path(path).parent_path() / sc.bridge.params).string();
  // A law config and a plugin path with a '/' are relative to the scenario
  // file too (a bare plugin name is looked up next to the binaries).
  const auto dir = std::filesystem::path(path).parent_path();
  for (auto& cs : sc.controllers) {
    if (!cs.law_config.empty() && std::filesystem::path(cs.law_config).is_relative())
      cs.law_config = (dir / cs.law_config).string();
    const std::string pre = "plugin:";
    if (cs.law.rfind(pre, 0) == 0) {
      const std::string lib = cs.law.substr(pre.size());
      if (lib.find('/') != std::string::npos && std::filesystem::path(lib).is_relative())
        cs.law = pre + (dir / lib).string();
    }
  }
  if (!sc.security.empty() && std::filesystem::path(sc.security).is_relative())
    sc.security = (std::filesystem::path(path).parent_path() / sc.security).string();
  return sc;
}

}  // namespace qcar::app
