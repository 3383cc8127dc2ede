#pragma once
// Scenarios of `qcar run` (TOML; schema in docs/scenario.md).
//
//   [run]    name, mode = "active"|"passive", timing = "lockstep"|"realtime"|"realtime_reliable",
//            duration [s] (default: the road's), rate [Hz], transport = "shm"|"udp"|"datasharing",
//            params (file, relative to the scenario), preset = "table"|"paper-design", timeout [s]
//   [road]   profile = "step" | "iso:CLASS:KMH[:SEED]"
//   [[controller]]  law = "pa"|"passive", strength, start [s], kill [s] (SIGKILL), stop [s] (SIGTERM)
//
// Every key is optional; an unknown key, a wrong type or a bad value throws
// ScenarioError naming the key (e.g. "controller[1].strength").
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "qcar/plant/rig.h"
#include "qcar/road/road.h"

namespace qcar::sim {

class ScenarioError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct ControllerSpec {
  std::string law = "pa";
  std::uint32_t strength = 10;
  double start = 0;   ///< [s] wall time after the plant starts
  double kill = -1;   ///< [s] SIGKILL at this time (< 0: never)
  double stop = -1;   ///< [s] SIGTERM at this time (< 0: never)
};

struct Scenario {
  std::string name = "default";
  std::string origin = "built-in default";
  plant::Mode mode = plant::Mode::Active;
  std::string timing = "lockstep";
  double duration = 0;  ///< [s]; <= 0: the road's natural duration
  double rate = 0;      ///< [Hz]; <= 0: simulation.control_rate
  std::string transport = "shm";
  std::string params_file;
  std::string preset = "table";
  double timeout = 0;   ///< [s]; <= 0: derived from the duration
  road::RoadSpec road;
  std::vector<ControllerSpec> controllers{ControllerSpec{}};
};

/// The built-in default: active rig, PA controller, the step road, lockstep.
Scenario default_scenario();
Scenario parse_scenario(const std::string& toml_text, const std::string& origin);
Scenario load_scenario_file(const std::string& path);

}  // namespace qcar::sim
