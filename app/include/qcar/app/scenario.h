#pragma once
// Scenarios of `qcar run` (TOML; schema in docs/scenario.md).
//
//   [run]    name, mode = "active"|"passive", timing = "lockstep"|"realtime"|"realtime_reliable",
//            duration [s] (default: the road's), rate [Hz], transport = "shm"|"udp"|"datasharing",
//            params (file, relative to the scenario), preset = "table"|"paper-design", timeout [s],
//            hosts = "none"|"netns", discovery = "multicast"|"peers"|"server",
//            live = PORT (qcar-live beside the run: the Foxglove protocol and the live page; 0: any free port)
//            rt_priority = 0..99 (SCHED_FIFO for the loop's processes; 0: off; docs/realtime.md)
//   [road]   profile = "step" | "iso:CLASS:KMH[:SEED]", cpus
//   [[controller]]  law = "pa"|"passive"|"lqr"|"skyhook"|"groundhook"|"plugin:PATH.so", law_config, strength, start [s], kill [s] (SIGKILL), stop [s] (SIGTERM), cpus
//   [plant]  backend = "sim" | "bridge", cpus (the rig node's)
//   [bridge] rig = "emulator" | "HOST:PORT", params (the emulator's file), noise [m], noise_seed, watchdog [periods], cpus (the emulator's)
//   cpus: the process's CPU affinity ("0", "0,2", "1-3"; --cpus); default: unchanged
//   [record] file (.mcap; relative to --out DIR, else to the working directory; default run.mcap),
//            topics = ["qcar/measurement", ...] (default: every qcar topic), chunk_ms [ms] (default 100)
//            The table's presence turns recording on (qcar-recorder, started before the others).
//
// Every key is optional; an unknown key, a wrong type or a bad value throws
// ScenarioError naming the key (e.g. "controller[1].strength").
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "qcar/plant/rig.h"
#include "qcar/road/road.h"

namespace qcar::app {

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
  std::string law_config{};  ///< --law-config of the process ("" : the law's defaults)
  std::string cpus{};        ///< --cpus of the process ("": unchanged)
};

/// [record]: qcar-recorder started by `qcar run` (see docs/scenario.md).
struct RecordSpec {
  bool enabled = false;             ///< the scenario has a [record] table (or --record was given)
  std::string file;                 ///< as written; empty: run.mcap
  std::vector<std::string> topics;  ///< empty: every qcar topic
  double chunk_ms = 0;              ///< <= 0: the recorder's default (100 ms)
};

/// [plant] backend = "bridge": qcar-bridge in qcar-plant's place, facing a
/// rig over the UDP rig link (docs/rig-link.md); [bridge] says which rig.
struct BridgeSpec {
  std::string rig = "emulator";  ///< "emulator" (qcar-rig-emulator, started by qcar run) or "HOST:PORT" (a real rig)
  std::string params;            ///< the emulator's parameter file ([effects]: what the rig has that the model lacks)
  double noise = 0;              ///< the emulator's sensor noise [m] (standard deviation on xr, xb, xw)
  std::uint64_t noise_seed = 1;
  std::uint32_t watchdog = 10;   ///< the emulator's watchdog [periods]
  std::string cpus;              ///< the emulator's --cpus ("": unchanged)
};

/// The topics qcar-recorder can record (the values [record].topics accepts).
const std::vector<std::string>& recordable_topics();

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
  std::string security;  ///< DDS Security keystore DIR; "" = unsecured (docs/security.md)
  std::string hosts = "none";           ///< "none" | "netns": every process on a host of its own (run_hosts.h)
  std::string discovery = "multicast";  ///< "multicast" | "peers" | "server" (with hosts = "netns")
  int live = -1;  ///< qcar-live's port beside the run (docs/live.md); < 0: none, 0: any free port
  road::RoadSpec road;
  std::vector<ControllerSpec> controllers{ControllerSpec{}};
  RecordSpec record;
  std::string backend = "sim";  ///< [plant] backend: "sim" (qcar-plant) | "bridge" (qcar-bridge)
  std::string plant_cpus;       ///< [plant] cpus: the rig node's --cpus
  std::string road_cpus;        ///< [road] cpus
  int rt_priority = 0;          ///< [run] rt_priority: --rt-priority of road, controllers, rig node, emulator
  BridgeSpec bridge;
};

/// The built-in default: active rig, PA controller, the step road, lockstep.
Scenario default_scenario();
Scenario parse_scenario(const std::string& toml_text, const std::string& origin);
Scenario load_scenario_file(const std::string& path);

}  // namespace qcar::app
