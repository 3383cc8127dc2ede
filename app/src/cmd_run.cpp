// qcar run: the co-simulation of a scenario as separate processes over DDS.
//
// Launches qcar-road, the scenario's qcar-controller(s) and qcar-plant
// (found next to the qcar executable) on a private domain, waits for the
// plant to finish, stops the others, and prints the run's summary. Ctrl-C
// (SIGINT) or SIGTERM stops every child (SIGTERM, then SIGKILL after a
// grace period); the children also die with their parent (PR_SET_PDEATHSIG);
// a child that crashes stops the run with its log's tail on stderr.
//
// With recording on ([record] in the scenario or --record FILE), qcar-recorder
// is started FIRST and the others only once it has printed its ready line
// (every reader exists; the lockstep writers are TRANSIENT_LOCAL, so samples
// written before discovery completes reach it from their history), and it
// is stopped LAST, with SIGTERM after every other child has ended, so the
// file gets its summary and footer. The run summary names the file and
// gives per-topic counts and losses from the file's own metadata.
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstring>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <thread>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "qcar/config/load.h"
#include "qcar/idl/dds.h"
#include "qcar/idl/launch.h"
#include "qcar/idl/node.h"
#include "qcar/controller/provenance.h"
#include "qcar/recorder/mcap.h"
#include "qcar/recorder/measured_csv.h"
#include "qcar/security/secure.h"
#include "qcar/cli/cli.h"
#include "qcar/app/commands.h"
#include "qcar/app/cli_util.h"
#include "qcar/cli/params.h"
#include "qcar/sim/closed_loop.h"
#include "qcar/app/commands.h"
#include "qcar/app/run_report.h"
#include "qcar/app/run_hosts.h"
#include "qcar/app/scenario.h"

namespace qcar::app {

using namespace qcar::sim;  // the in-process runs and figures
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
namespace msg = qcar::msg;

struct RunOptions {
  std::string scenario;
  bool realtime = false;
  std::string out;
  int domain = -1;
  std::string transport;
  std::string profiles;
  std::string record;  ///< --record FILE.mcap
  int live = -1;       ///< --live PORT (qcar-live beside the run)
  idl::JsonOutput json;  ///< --json [FILE]
  // Overrides of the scenario's [run] and [road] keys (empty / <= 0: the scenario's).
  std::string params, preset, mode, road, timing;
  double duration = 0;
  bool quiet = false;    ///< no progress line
  std::string secure;  ///< --secure DIR (keystore)
  std::string hosts, discovery;  ///< --hosts none|netns, --discovery multicast|peers|server
  int rt_priority = -1;  ///< --rt-priority N (< 0: run.rt_priority)
};

/// What the recorder wrote, read back from the closed file's summary and its
/// "qcar.recorder" metadata (per-topic messages and losses).
struct RecordingSummary {
  std::string file;
  std::uint64_t messages = 0, bytes = 0;
  struct Topic {
    std::uint64_t messages = 0, seq_gaps = 0, seq_backwards = 0, seq_skips = 0, dds_lost = 0;
    std::uint64_t missing = 0;  ///< measurement/state: plant periods not in the file
    std::uint64_t lost = 0;     ///< max(seq_gaps + dds_lost, missing)
    double max_lag_s = 0;
  };
  std::map<std::string, Topic> topics;
};

RecordingSummary read_recording(const std::string& file) {
  namespace mc = recorder::mcap;
  RecordingSummary r;
  r.file = file;
  const auto bytes = mc::load_file(file);
  r.bytes = bytes.size();
  const mc::IndexedReader reader(mc::ByteSpan(bytes.data(), bytes.size()), file);
  if (reader.statistics()) r.messages = reader.statistics()->message_count;
  bool found = false;
  for (const auto& mi : reader.metadata_indexes()) {
    if (mi.name != "qcar.recorder") continue;
    found = true;
    const auto md = reader.read_metadata(mi);
    const auto get = [&](const std::string& key) -> std::string {
      const auto it = md.metadata.find(key);
      if (it == md.metadata.end())
        throw std::runtime_error(fmt::format("qcar run: {}: metadata qcar.recorder has no '{}'", file, key));
      return it->second;
    };
    for (const auto& [key, value] : md.metadata) {
      const auto dot = key.rfind(".messages");
      if (dot == std::string::npos || dot + 9 != key.size()) continue;
      const std::string topic = key.substr(0, dot);
      RecordingSummary::Topic t;
      t.messages = std::stoull(value);
      t.seq_gaps = std::stoull(get(topic + ".seq_gaps"));
      t.seq_backwards = std::stoull(get(topic + ".seq_backwards"));
      t.dds_lost = std::stoull(get(topic + ".dds_sample_lost"));
      t.max_lag_s = std::stod(get(topic + ".max_lag_s"));
      if (const auto it = md.metadata.find(topic + ".seq_skips"); it != md.metadata.end())
        t.seq_skips = std::stoull(it->second);
      r.topics[topic] = t;
    }
  }
  if (!found) throw std::runtime_error(fmt::format("qcar run: {}: no qcar.recorder metadata (losses)", file));
  return r;
}

std::string tail(const std::string& path, std::size_t lines = 15) {
  std::ifstream f(path);
  std::vector<std::string> all;
  for (std::string l; std::getline(f, l);) all.push_back(l);
  std::string out;
  for (std::size_t i = all.size() > lines ? all.size() - lines : 0; i < all.size(); ++i) out += "    " + all[i] + "\n";
  return out;
}

struct Child;
void plant_args_add_link(Child& bridge, const std::string& host_port);

struct Child {
  std::string role;
  std::string log;
  std::vector<std::string> args;
  std::string binary;
  double start = 0, kill = -1, stop = -1;
  idl::Process proc;
  bool started = false, expected_end = false;
};

/// "exited with code N", or "killed by SIGKILL" for a signal death (128 + signal).
std::string exit_text(int code) {
  if (code > 128 && code < 128 + 65) {
    const char* name = sigabbrev_np(code - 128);
    if (name) return fmt::format("killed by SIG{}", name);
  }
  return fmt::format("exited with code {}", code);
}

/// The message of the last "...: error: MESSAGE" line of a child's log (empty if none).
/// The last line of `log` that contains `marker` ("" if none).
std::string last_line_with(const std::string& log, const std::string& marker) {
  std::ifstream f(log);
  std::string found;
  for (std::string l; std::getline(f, l);)
    if (l.find(marker) != std::string::npos) found = l;
  return found;
}

std::string last_error_line(const std::string& log) {
  const std::string l = last_line_with(log, ": error: ");
  return l.empty() ? l : l.substr(l.find(": error: ") + 9);
}

void plant_args_add_link(Child& bridge, const std::string& host_port) {
  bridge.args.insert(bridge.args.end(), {"--rig-link", host_port});
}

void run_scenario(const RunOptions& ro) {
  Scenario sc;
  try {
    sc = ro.scenario.empty() ? default_scenario() : load_scenario_file(ro.scenario);
  } catch (const ScenarioError& e) {
    throw UsageError(e.what());
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  if (ro.realtime && sc.timing == "lockstep") sc.timing = "realtime";
  try {  // command-line overrides (bad values: usage errors naming the option)
    if (!ro.timing.empty()) sc.timing = ro.timing;
    if (!ro.params.empty()) sc.params_file = ro.params;
    if (!ro.preset.empty()) sc.preset = ro.preset;
    if (!ro.mode.empty()) sc.mode = plant::mode_from_string(ro.mode);
    if (!ro.road.empty()) sc.road = road::RoadSpec::parse(ro.road);
    if (ro.duration > 0) sc.duration = ro.duration;
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  if (!ro.transport.empty()) sc.transport = ro.transport;
  if (!ro.hosts.empty()) sc.hosts = ro.hosts;
  if (!ro.discovery.empty()) sc.discovery = ro.discovery;
  if (ro.rt_priority >= 0) sc.rt_priority = ro.rt_priority;
  if (sc.discovery != "multicast" && sc.hosts != "netns")
    throw UsageError(fmt::format("--discovery {} needs --hosts netns (the peers are the hosts)", sc.discovery));
  if (sc.hosts == "netns") sc.transport = "udp";  // hosts share no memory: the UDP profile
  if (sc.controllers.empty() && sc.timing == "lockstep")
    throw UsageError("a lockstep run needs at least one controller");

  config::Params params = cli::load_params(sc.params_file, sc.preset);
  if (sc.rate > 0) params.simulation.control_rate = sc.rate;
  const double rate = params.simulation.control_rate;
  const double duration = sc.duration > 0 ? sc.duration : road::make_road(sc.road, params, rate)->duration();
  const bool lockstep = sc.timing == "lockstep";
  const double timeout = sc.timeout > 0 ? sc.timeout : (lockstep ? 60.0 + 20.0 * duration : 30.0 + 2.0 * duration);

  std::string profiles = idl::find_profiles_file(ro.profiles);
  const int domain = ro.domain >= 0 ? ro.domain : idl::private_domain();
  fs::path dir;
  bool temp_dir = false;
  if (!ro.out.empty()) {
    dir = ro.out;
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) throw UsageError(fmt::format("--out {}: cannot create the directory: {}", ro.out, ec.message()));
  } else {
    dir = fs::temp_directory_path() / fmt::format("qcar-run-{}", getpid());
    fs::create_directories(dir);
    temp_dir = true;
  }
  const std::string signals = (dir / "signals.csv").string();
  // --hosts netns: a host per process, the run's discovery in dir/profiles.xml (run_hosts.h).
  std::unique_ptr<RunHosts> hosts;
  if (sc.hosts == "netns") {
    std::vector<std::string> roles = {"road", "plant", "recorder"};
    for (std::size_t i = 0; i < sc.controllers.size(); ++i) roles.push_back(fmt::format("controller-{}", i + 1));
    hosts = std::make_unique<RunHosts>(roles, idl::discovery_from_string(sc.discovery), profiles, dir.string());
    profiles = hosts->profiles();
    fmt::print(stderr, "qcar run: {}\n", hosts->describe());
  }
  const std::string plant_summary = (dir / "plant-summary.json").string();
  const std::string timing_csv = (dir / "timing.csv").string();  // for DIR/report.html

  std::vector<std::string> common = {"--domain", std::to_string(domain), "--profiles", profiles,
                                     "--transport", sc.transport, "--rate", fmt::format("{}", rate)};
  if (!sc.params_file.empty()) common.insert(common.end(), {"--params", sc.params_file});
  common.insert(common.end(), {"--preset", sc.preset});
  const std::vector<std::string> qos = {"--timing", sc.timing};
  // The loop's processes (road, controllers, rig node, emulator) get the
  // real-time set-up; the recorder, which writes files, stays at the default
  // policy so that it never takes a CPU from the period.
  auto add_realtime = [&](std::vector<std::string>& args, const std::string& cpus) {
    if (sc.rt_priority > 0) args.insert(args.end(), {"--rt-priority", std::to_string(sc.rt_priority)});
    if (!cpus.empty()) args.insert(args.end(), {"--cpus", cpus});
  };

  // What ran (summary.json, the recording's qcar.provenance record).
  const std::string law = sc.mode == plant::Mode::Passive || sc.controllers.empty() ? std::string("passive")
                                                                                   : sc.controllers.front().law;
  const controller::Provenance prov = controller::provenance(
      params, {sc.params_file, sc.preset, law, fmt::format("{} ({})", sc.name, sc.origin), sc.road.to_string()});

  std::vector<Child> children;
  {
    Child road;
    road.role = "road";
    road.binary = idl::find_binary("qcar-road");
    road.args = common;
    road.args.insert(road.args.end(), qos.begin(), qos.end());
    road.args.insert(road.args.end(), {"--road", sc.road.to_string()});
    add_realtime(road.args, sc.road_cpus);
    children.push_back(std::move(road));
  }
  for (std::size_t i = 0; i < sc.controllers.size(); ++i) {
    const auto& cs = sc.controllers[i];
    Child c;
    c.role = fmt::format("controller-{}", i + 1);
    c.binary = idl::find_binary("qcar-controller");
    c.args = common;
    c.args.insert(c.args.end(), qos.begin(), qos.end());
    c.args.insert(c.args.end(), {"--law", cs.law, "--strength", std::to_string(cs.strength), "--id",
                                 std::to_string(i + 1), "--name", c.role});
    if (!cs.law_config.empty()) c.args.insert(c.args.end(), {"--law-config", cs.law_config});
    add_realtime(c.args, cs.cpus);
    c.start = cs.start;
    c.kill = cs.kill;
    c.stop = cs.stop;
    children.push_back(std::move(c));
  }
  const bool bridged = sc.backend == "bridge";
  const bool emulated = bridged && sc.bridge.rig == "emulator";
  {
    // The rig node: qcar-plant (the simulated rig) or qcar-bridge (a rig
    // behind the UDP rig link: the same topics and QoS).
    Child p;
    p.role = bridged ? "bridge" : "plant";
    p.binary = idl::find_binary(bridged ? "qcar-bridge" : "qcar-plant");
    p.args = common;
    p.args.insert(p.args.end(), {"--mode", plant::to_string(sc.mode), "--duration", fmt::format("{}", duration),
                                 "--out", signals, "--summary", plant_summary, "--timing", sc.timing});
    if (bridged && !emulated) p.args.insert(p.args.end(), {"--rig-link", sc.bridge.rig});
    if (!temp_dir) for (const auto& a : plant_timing_args(timing_csv)) p.args.push_back(a);
    add_realtime(p.args, sc.plant_cpus);
    children.push_back(std::move(p));
  }
  for (auto& c : children) c.log = (dir / (c.role + ".log")).string();
  Child& plant = children.back();
  if (sc.record.enabled || !ro.record.empty()) {
    // The recording starts at period 0: the plant waits for the recorder's
    // reader of qcar/measurement besides its controllers' (a secured recorder
    // authenticates after the others: docs/security.md).
    std::size_t readers = 1;
    for (const auto& c : children) readers += c.role.rfind("controller", 0) == 0 ? 1 : 0;
    plant.args.insert(plant.args.end(), {"--wait-readers", std::to_string(readers)});
  }

  // The recorder: not in `children` (started first, stopped last).
  const bool recording = sc.record.enabled || !ro.record.empty();
  std::string record_file;
  Child rec;
  if (recording) {
    if (!ro.record.empty()) {
      record_file = ro.record;  // a command-line path: as given
    } else {
      const fs::path f = sc.record.file.empty() ? fs::path("run.mcap") : fs::path(sc.record.file);
      record_file = (f.is_relative() && !ro.out.empty() ? dir / f : f).string();
    }
    rec.role = "recorder";
    rec.binary = idl::find_binary("qcar-recorder");
    rec.log = (dir / "recorder.log").string();
    rec.args = {"--domain", std::to_string(domain), "--profiles", profiles, "--transport", sc.transport,
                "--timing", sc.timing, "--out", record_file, "--name", "recorder",
                "--stay"};  // qcar run stops it, last (below)
    if (!sc.record.topics.empty()) {
      std::string list;
      for (const auto& t : sc.record.topics) list += (list.empty() ? "" : ",") + t;
      rec.args.insert(rec.args.end(), {"--topics", list});
    }
    if (sc.record.chunk_ms > 0) rec.args.insert(rec.args.end(), {"--chunk-ms", fmt::format("{}", sc.record.chunk_ms)});
    for (const auto& [k, v] : prov) rec.args.insert(rec.args.end(), {"--meta", k + "=" + v});
  }

  // The live view (--live PORT or [run] live; docs/live.md): qcar-live, a
  // best-effort reader no writer waits for, started before the others (after
  // the recorder) and stopped last. Its end during the run is only reported:
  // the run does not depend on it.
  if (ro.live >= 0) sc.live = ro.live;
  Child live;
  bool live_bad_input = false;
  if (sc.live >= 0) {
    if (sc.hosts == "netns") throw UsageError("--live: not with --hosts netns (qcar-live runs on the local host)");
    if (!(ro.secure.empty() ? sc.security : ro.secure).empty())
      throw UsageError("--live: not in a secured run (qcar-live has no DDS Security identity)");
    live.role = "live";
    live.binary = idl::find_binary("qcar-live");
    live.log = (dir / "live.log").string();
    live.args = {"--domain", std::to_string(domain), "--profiles", profiles, "--transport", sc.transport,
                 "--port", std::to_string(sc.live), "--name", "live"};
  }
  auto start_live = [&]() -> std::string {
    live.proc = idl::Process(live.binary, live.args, live.log);
    live.started = true;
    const auto end = Clock::now() + std::chrono::seconds(30);
    for (;;) {
      {
        std::ifstream f(live.log);
        for (std::string l; std::getline(f, l);)
          if (l.rfind("qcar-live: ready: ", 0) == 0) {
            fmt::print(stderr, "qcar run: live view at {}\n", l.substr(std::strlen("qcar-live: ready: ")));
            return {};
          }
      }
      if (!live.proc.running()) {
        live_bad_input = live.proc.exit_code() == idl::kExitBadInput;  // its port in use: bad input of this run too
        return fmt::format("qcar-live exited with code {} before it was ready: {}", live.proc.exit_code().value_or(-1),
                           last_error_line(live.log));
      }
      if (idl::g_stop) return "interrupted";
      if (Clock::now() > end) return "qcar-live not ready within 30 s";
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  };
  auto stop_live = [&] {
    if (!live.started || !live.proc.running()) return;
    live.proc.signal(SIGTERM);
    if (!live.proc.wait(std::chrono::seconds(5))) live.proc.stop(std::chrono::milliseconds(0));
  };
  bool live_gone_reported = false;

  // The rig emulator (bridge to "emulator"): like the recorder, started first
  // and stopped last; the bridge is told its port once it listens.
  Child emu;
  const std::string emu_port_file = (dir / "emulator.port").string();
  if (emulated) {
    emu.role = "rig-emulator";
    emu.binary = idl::find_binary("qcar-rig-emulator");
    emu.log = (dir / "rig-emulator.log").string();
    std::error_code ec;
    fs::remove(emu_port_file, ec);
    emu.args = {"--bind", "127.0.0.1:0", "--port-file", emu_port_file, "--mode", plant::to_string(sc.mode),
                "--rate", fmt::format("{}", rate), "--timing", lockstep ? "lockstep" : "realtime",
                "--preset", sc.preset, "--noise", fmt::format("{}", sc.bridge.noise), "--noise-seed",
                std::to_string(sc.bridge.noise_seed), "--watchdog", std::to_string(sc.bridge.watchdog),
                "--summary", (dir / "rig-emulator-summary.json").string()};
    // The emulated rig's base starts where the road starts (road sample 0, from the same generator the road runs).
    const road::RoadSample r0 = road::make_road(sc.road, params, rate)->next();
    emu.args.insert(emu.args.end(), {"--road-start", fmt::format("{},{},{}", r0.t, r0.xr, r0.vr)});
    const std::string emu_params = !sc.bridge.params.empty() ? sc.bridge.params : sc.params_file;
    if (!emu_params.empty()) emu.args.insert(emu.args.end(), {"--params", emu_params});
    add_realtime(emu.args, sc.bridge.cpus);
  }
  auto start_emulator = [&]() -> std::string {
    emu.proc = idl::Process(emu.binary, emu.args, emu.log);
    emu.started = true;
    const auto end = Clock::now() + std::chrono::seconds(10);
    for (;;) {
      std::ifstream f(emu_port_file);
      std::string port;
      if (f >> port) {
        plant_args_add_link(children.back(), "127.0.0.1:" + port);
        return {};
      }
      if (!emu.proc.running())
        return fmt::format("qcar-rig-emulator exited with code {} before it listened", emu.proc.exit_code().value_or(-1));
      if (Clock::now() > end) return "qcar-rig-emulator did not listen within 10 s";
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  };
  // DDS Security: every process its own identity (its role name) from the keystore.
  const std::string keystore = ro.secure.empty() ? sc.security : ro.secure;
  try {
    if (!keystore.empty() && sc.transport == "datasharing")
      throw security::SecurityError("--secure: data-sharing delivery cannot be secured; use transport shm or udp");
    for (auto& c : children) security::secure_child(keystore, c.role, c.args);
    if (recording) security::secure_child(keystore, rec.role, rec.args);
  } catch (const security::SecurityError& e) {
    throw UsageError(e.what());
  }

  fmt::print(stderr, "qcar run: scenario '{}' ({}), {} rig, road {}, {} controller(s), {}, {}, domain {}\n", sc.name,
             sc.origin, plant::to_string(sc.mode), sc.road.to_string(), sc.controllers.size(), sc.timing, sc.transport,
             domain);

  if (recording) fmt::print(stderr, "qcar run: recording to {} (qcar-recorder first, stopped last)\n", record_file);

  idl::g_stop = false;
  idl::install_stop_handlers();
  const auto t0 = Clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
  auto stop_all = [&] {
    for (auto& c : children)
      if (c.started) c.proc.signal(SIGTERM);
    const auto end = Clock::now() + std::chrono::seconds(3);
    for (auto& c : children)
      if (c.started) {
        auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now());
        if (!c.proc.wait(std::max(left, std::chrono::milliseconds(0)))) c.proc.stop(std::chrono::milliseconds(0));
      }
  };
  auto start = [&](Child& c) {
    c.proc = hosts ? hosts->spawn(c.role, c.binary, c.args, c.log) : idl::Process(c.binary, c.args, c.log);
    c.started = true;
  };
  // Last: SIGTERM closes the file (summary, footer); a recorder that does not
  // end within 10 s is killed, and the file left as a crash would.
  std::string rec_failure;
  auto stop_recorder = [&] {
    if (!rec.started || !rec.proc.running()) return;
    rec.proc.signal(SIGTERM);
    if (!rec.proc.wait(std::chrono::seconds(10))) {
      rec.proc.stop(std::chrono::milliseconds(0));
      rec_failure = "qcar-recorder did not close the file within 10 s of SIGTERM (killed)";
    }
  };
  // The recorder's readiness: its ready line in its log (every reader exists,
  // the file is open), or its end (a bad path, a full disk: reported at once).
  auto wait_recorder_ready = [&] {
    const auto end = Clock::now() + std::chrono::seconds(30);
    for (;;) {
      {
        std::ifstream f(rec.log);
        for (std::string l; std::getline(f, l);)
          if (l.rfind("qcar-recorder: ready:", 0) == 0) return std::string();
      }
      if (!rec.proc.running())
        return fmt::format("qcar-recorder exited with code {} before it was ready",
                           rec.proc.exit_code().value_or(-1));
      if (idl::g_stop) return std::string("interrupted");
      if (Clock::now() > end) return std::string("qcar-recorder not ready within 30 s");
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  };

  auto stop_emulator = [&] {
    if (!emu.started || !emu.proc.running()) return;
    emu.proc.signal(SIGTERM);
    if (!emu.proc.wait(std::chrono::seconds(3))) emu.proc.stop(std::chrono::milliseconds(0));
  };

  std::string failure;
  int plant_code = -1;
  double next_progress = 1.0;
  // The progress line follows the plant's own qcar/progress (its flow control
  // for the road): one more reader of a small keep-last topic.
  // Not in a secured run: an unauthenticated reader would be refused (and logged as such by every process).
  idl::load_profiles(profiles);
  std::unique_ptr<idl::Participant> watcher;
  idl::Reader<msg::Progress> progress_r;
  if (keystore.empty()) {
    watcher = std::make_unique<idl::Participant>(domain, idl::transport_from_string(sc.transport), "qcar-run");
    progress_r = watcher->reader<msg::Progress, msg::ProgressPubSubType>(idl::topic::progress, "qcar.progress.r");
  }
  std::uint64_t plant_period = 0;
  try {
    if (recording) {
      start(rec);
      failure = wait_recorder_ready();
    }
    if (failure.empty() && live.role == "live") failure = start_live();
    if (failure.empty() && emulated) failure = start_emulator();
    if (failure.empty())
      for (auto& c : children)
        if (c.start <= 0) start(c);
    for (; failure.empty();) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      const double t = elapsed();
      if (idl::g_stop) {
        failure = "interrupted";
        break;
      }
      for (auto& c : children) {
        if (!c.started && c.start > 0 && t >= c.start) start(c);
        if (c.started && c.kill >= 0 && t >= c.kill && !c.expected_end) {
          fmt::print(stderr, "qcar run: {}: SIGKILL at {:.2f} s (scenario)\n", c.role, t);
          c.proc.signal(SIGKILL);
          c.expected_end = true;
        }
        if (c.started && c.stop >= 0 && t >= c.stop && !c.expected_end) {
          fmt::print(stderr, "qcar run: {}: SIGTERM at {:.2f} s (scenario)\n", c.role, t);
          c.proc.signal(SIGTERM);
          c.expected_end = true;
        }
      }
      if (!plant.proc.running()) {
        plant_code = plant.proc.exit_code().value_or(-1);
        if (plant_code != 0) {
          // The plant's own words first: a dead peer is named there (which process, which period).
          const std::string why = last_error_line(plant.log);
          failure = why.empty() ? fmt::format("qcar-{} {}", plant.role, exit_text(plant_code))
                                : fmt::format("{}: {} ({})", plant.role, why, exit_text(plant_code));
        }
        break;
      }
      for (auto& c : children)
        if (&c != &plant && c.started && !c.expected_end && !c.proc.running() && c.proc.exit_code() != 0) {
          failure = fmt::format("{} {}", c.role, exit_text(*c.proc.exit_code()));
          break;
        }
      if (!failure.empty()) break;
      if (live.started && !live.proc.running() && !live_gone_reported) {
        live_gone_reported = true;
        fmt::print(stderr, "qcar run: qcar-live exited with code {} during the run (the run goes on; {})\n",
                   live.proc.exit_code().value_or(-1), live.log);
      }
      if (rec.started && !rec.proc.running()) {
        failure = fmt::format("qcar-recorder exited with code {} during the run", rec.proc.exit_code().value_or(-1));
        break;
      }
      if (t > timeout) {
        failure = fmt::format("timed out after {:.0f} s (run.timeout)", timeout);
        break;
      }
      if (!ro.quiet && t >= next_progress) {  // about once a second on stderr (--quiet: none)
        next_progress += 1.0;
        if (watcher) {
          msg::Progress pg;
          while (progress_r.take(pg)) plant_period = std::max(plant_period, pg.seq());
          fmt::print(stderr, "qcar run: progress: {:.3f} of {:.3f} s simulated (period {}), {:.0f} s wall\n",
                     static_cast<double>(plant_period) / rate, duration, plant_period, t);
        } else if (const auto line = last_line_with(plant.log, ": progress: "); !line.empty()) {
          // Secured: the plant's own progress line (its log), not a reader the access control would refuse.
          fmt::print(stderr, "qcar run: {}: {}\n", plant.role, line.substr(line.find("progress: ")));
        }
      }
    }
    // The others end by themselves when the plant says FINISHED; give them a moment.
    const auto end = Clock::now() + std::chrono::seconds(failure.empty() ? 3 : 0);
    for (auto& c : children)
      if (c.started && &c != &plant) {
        auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now());
        c.proc.wait(std::max(left, std::chrono::milliseconds(0)));
      }
    stop_all();
    stop_emulator();
    stop_recorder();
    stop_live();
  } catch (...) {
    stop_all();
    stop_emulator();
    stop_recorder();
    stop_live();
    throw;
  }
  const double wall = elapsed();
  for (const auto& c : children)
    if (c.started && c.proc.exit_code() && *c.proc.exit_code() > 128 && c.expected_end)
      fmt::print(stderr, "qcar run: {}: {} (scenario)\n", c.role, exit_text(*c.proc.exit_code()));
  if (failure.empty() && !rec_failure.empty()) failure = rec_failure;
  if (!failure.empty()) {
    if (failure != "interrupted") fmt::print(stderr, "qcar run: {}\n", failure);  // the cause first, the logs after
    if (emu.started && fs::exists(emu.log))
      fmt::print(stderr, "qcar run: rig-emulator log ({}):\n{}", emu.log, tail(emu.log));
    if (rec.started && fs::exists(rec.log) && rec.proc.exit_code().value_or(0) != 0)
      fmt::print(stderr, "qcar run: recorder log ({}):\n{}", rec.log, tail(rec.log));
    for (auto& c : children)
      if (c.started && fs::exists(c.log) && (c.proc.exit_code().value_or(0) != 0 || &c == &plant))
        fmt::print(stderr, "qcar run: {} log ({}):\n{}", c.role, c.log, tail(c.log));
    if (failure == "interrupted") {
      fmt::print(stderr, "qcar run: interrupted; every child stopped\n");
      set_exit_code(130);
      return;
    }
    if (live_bad_input) throw UsageError(failure);
    if (fs::exists(signals + ".partial"))
      fmt::print(stderr, "qcar run: the signals up to the plant's last period are in {}.partial\n", signals);
    throw std::runtime_error("qcar run: " + failure + (temp_dir ? fmt::format(" (logs kept in {})", dir.string()) : ""));
  }

  // Summary from what the plant wrote.
  auto d = recorder::read_measured_csv(signals);
  // The run's provenance in signals.csv's header (the plant knows its
  // parameter set but not the scenario or the controllers' law).
  if (!temp_dir) {
    for (const auto& [k, v] : prov) d.metadata.try_emplace(k, v);
    recorder::write_measured_csv(signals, d);
  }
  ClosedLoopResult r;
  r.mode = sc.mode;
  r.control_rate = rate;
  const auto& t = d.col("t");
  for (std::size_t k = 0; k < d.rows(); ++k) {
    LoopSample s;
    s.state.t = t[k];
    s.state.xr = d.col("xr")[k];
    s.state.xb = d.col("xb")[k];
    s.state.xw = d.col("xw")[k];
    s.state.ab = d.col("ab")[k];
    if (d.has("ua")) s.state.ua = d.col("ua")[k];
    if (d.has("fhyd")) s.state.fhyd = d.col("fhyd")[k];
    r.samples.push_back(s);
  }
  const ResponseMetrics m = metrics(r);
  std::ifstream ps(plant_summary);
  const auto counters = nlohmann::json::parse(ps);

  nlohmann::json j;
  j["scenario"] = {{"name", sc.name}, {"origin", sc.origin}, {"mode", plant::to_string(sc.mode)},
                   {"road", sc.road.to_string()}, {"timing", sc.timing}, {"transport", sc.transport},
                   {"duration_s", duration}, {"control_rate_hz", rate}, {"controllers", sc.controllers.size()},
                   {"domain", domain}, {"backend", sc.backend}};
  if (bridged) j["scenario"]["rig"] = sc.bridge.rig;
  j["response"] = to_json(m);
  j["plant"] = counters;
  j["wall_time_s"] = wall;
  j["provenance"] = nlohmann::json::object();
  for (const auto& [k, v] : prov) j["provenance"][k] = v;
  if (hosts) j["hosts"] = hosts->to_json();
  std::optional<RecordingSummary> recsum;
  if (recording) {
    recsum = read_recording(record_file);
    // One measurement and one plant state per period: what the file lacks of
    // them is lost, whether or not the recorder could see it (samples a
    // writer still held when its process ended never reached it).
    const auto periods = counters.value("periods", std::uint64_t{0});
    nlohmann::json topics = nlohmann::json::object();
    std::uint64_t lost = 0;
    for (auto& [name, t] : recsum->topics) {
      std::uint64_t topic_lost = t.seq_gaps + t.dds_lost;
      nlohmann::json jt = {{"messages", t.messages},           {"seq_gaps", t.seq_gaps},
                           {"seq_backwards", t.seq_backwards}, {"seq_skips", t.seq_skips},
                           {"dds_sample_lost", t.dds_lost},
                           {"max_lag_s", t.max_lag_s}};
      if (name == idl::topic::measurement || name == idl::topic::state) {
        const std::uint64_t distinct = t.messages - std::min(t.messages, t.seq_backwards);
        t.missing = periods > distinct ? periods - distinct : 0;
        jt["missing"] = t.missing;
        topic_lost = std::max(topic_lost, t.missing);
      }
      t.lost = topic_lost;
      jt["lost"] = topic_lost;
      topics[name] = jt;
      // qcar/status and qcar/progress are keep-last 1 (only the newest value
      // matters; a superseded one may be overwritten): shown, not summed.
      if (name != idl::topic::status && name != idl::topic::progress) lost += topic_lost;
    }
    j["recording"] = {{"file", fs::absolute(record_file).string()}, {"messages", recsum->messages},
                      {"bytes", recsum->bytes}, {"lost", lost}, {"topics", topics}};
  }
  if (!temp_dir) write_file_atomic((dir / "summary.json").string(), j.dump(2) + "\n");
  if (!temp_dir) {  // DIR/report.html: app/src/run_report.cpp
    RunReportInput rin{fmt::format("qcar run: scenario '{}'", sc.name), run_report_facts(j), signals, timing_csv, rate,
                       idl::realtime_ns() - static_cast<std::int64_t>(elapsed() * 1e9), {}};
    for (const auto& c : children) add_run_report_events(rin, c.role, c.start, c.kill, c.stop);
    write_run_report(rin, (dir / "report.html").string());
  }

  if (ro.json.on) ro.json.write(j.dump(2));
  if (!ro.json.on || !ro.json.file.empty()) {
    fmt::print("qcar run: {} s of {} rig{}, road {}, {} controller(s), {} over {} (domain {})\n", duration,
               plant::to_string(sc.mode), bridged ? fmt::format(" (bridge to {})", sc.bridge.rig) : std::string(),
               sc.road.to_string(), sc.controllers.size(), sc.timing, sc.transport, domain);
    if (hosts) fmt::print("  {}\n", hosts->describe());
    fmt::print("  body acceleration   peak {:+.4f} / {:+.4f} m/s^2, RMS {:.4f} m/s^2\n", m.ab_max, m.ab_min, m.ab_rms);
    fmt::print("  suspension travel   peak {:+.5f} / {:+.5f} m,     RMS {:.5f} m\n", m.susp_max, m.susp_min,
               m.susp_rms);
    fmt::print("  tyre deflection     peak {:+.5f} / {:+.5f} m,     RMS {:.5f} m\n", m.tyre_max, m.tyre_min,
               m.tyre_rms);
    fmt::print("  servovalve command  peak {:+.3f} / {:+.3f} V\n", m.ua_max, m.ua_min);
    fmt::print("  commands            late {}, missing {}, fallback periods {}, rejected samples {}\n",
               counters.value("late_commands", 0), counters.value("missing_commands", 0),
               counters.value("fallback_periods", 0), counters.value("rejected_samples", 0));
    fmt::print("  timing              {} periods, plant loop {:.3f} s ({:.0f} steps/s), wall {:.3f} s\n",
               counters.value("periods", 0), counters.value("wall_s", 0.0), counters.value("steps_per_s", 0.0), wall);
    if (counters.contains("link")) {
      const auto& l = counters["link"];
      fmt::print("  rig link            {}: {} frames accepted, {} rejected, round trip p50 {:.0f} us p99 {:.0f} us, "
                 "jitter p99 {:.0f} us, watchdog trips {}\n",
                 l.value("rig", std::string()), l.value("accepted", 0), l.value("rejected", 0), l.value("rtt_p50_us", 0.0),
                 l.value("rtt_p99_us", 0.0), l.value("jitter_p99_us", 0.0), l.value("watchdog_trips", 0));
    }
    if (recsum) {
      fmt::print("  recording           {}: {} messages, {} bytes\n", recsum->file, recsum->messages, recsum->bytes);
      for (const auto& [name, t] : recsum->topics)
        fmt::print("    {:<18} {:>8} messages, lost {} ({} by seq gaps, {} by DDS sample-lost{}), {} repeated, "
                   "{} skipped by the writer, max lag {:.1f} ms\n",
                   name, t.messages, t.lost, t.seq_gaps, t.dds_lost,
                   name == idl::topic::measurement || name == idl::topic::state
                       ? fmt::format(", {} periods missing", t.missing)
                       : std::string(),
                   t.seq_backwards, t.seq_skips, t.max_lag_s * 1e3);
    }
    if (!temp_dir) fmt::print("  wrote {} and {}\n", signals, (dir / "summary.json").string());
    if (!temp_dir) fmt::print("  report (pictures) {}\n", (dir / "report.html").string());
  }
  if (temp_dir) fs::remove_all(dir);
}

}  // namespace

void add_run_command(CLI::App& app) {
  auto opt = std::make_shared<RunOptions>();
  auto* sub = app.add_subcommand(
      "run", "Run a scenario as separate processes over DDS (plant, road, controllers) and print its summary");
  sub->add_option("scenario", opt->scenario, "Scenario TOML (docs/scenario.md); default: active rig, PA, step road");
  sub->add_flag("--realtime", opt->realtime, "Shorthand for --timing realtime (a lockstep run.timing becomes realtime)");
  sub->add_option("--out", opt->out, "Write DIR/signals.csv (measured-data format), DIR/summary.json and DIR/report.html (pictures)");
  sub->add_option("--domain", opt->domain, "DDS domain id (default: private, from the pid)")->check(CLI::Range(0, 232));
  sub->add_option("--transport", opt->transport, "shm | udp | datasharing (overrides run.transport)")
      ->check(CLI::IsMember({"shm", "udp", "datasharing"}));
  sub->add_option("--profiles", opt->profiles, "QoS profiles XML (default: $QCAR_PROFILES or the shipped file)");
  sub->add_option("--live", opt->live,
                  "Serve the run live on PORT with qcar-live: the Foxglove WebSocket protocol and a page at "
                  "http://127.0.0.1:PORT/ (0: any free port; docs/live.md; turns [run] live on)")
      ->check(CLI::Range(0, 65535));
  sub->add_option("--record", opt->record,
                  "Record every qcar topic (or [record].topics) to FILE.mcap with qcar-recorder (turns [record] on)");
  idl::add_json_option(*sub, opt->json, "the run's summary");
  sub->add_option("--timing", opt->timing, "Timing mode: lockstep | realtime | realtime_reliable (overrides run.timing)")
      ->check(CLI::IsMember({"lockstep", "realtime", "realtime_reliable"}));
  sub->add_option("--params", opt->params, "Parameter file, a partial overlay on the reference set (overrides run.params)");
  sub->add_option("--preset", opt->preset, "table | paper-design (overrides run.preset)")
      ->check(CLI::IsMember({"table", "paper-design"}));
  sub->add_option("--mode", opt->mode, "passive | active (overrides run.mode)")->check(CLI::IsMember({"passive", "active"}));
  sub->add_option("--road", opt->road, "step | iso:CLASS:KMH[:SEED] (overrides road.profile)");
  sub->add_option("--duration", opt->duration, "Run length [s] (overrides run.duration; default: the road's)")
      ->check(CLI::PositiveNumber);
  sub->add_flag("--quiet", opt->quiet, "No progress line on stderr (about once a second otherwise)");
  sub->add_option("--hosts", opt->hosts, "none | netns: every process on a network namespace of its own, over UDP (as root)")
      ->check(CLI::IsMember({"none", "netns"}));
  sub->add_option("--discovery", opt->discovery, "multicast | peers | server (with --hosts netns; overrides run.discovery)")
      ->check(CLI::IsMember({"multicast", "peers", "server"}));
  sub->add_option("--secure", opt->secure, "DDS Security keystore DIR: each process its identity (docs/security.md)");
  sub->add_option("--rt-priority", opt->rt_priority,
                  "SCHED_FIFO priority of road, controllers and rig node (and emulator), memory locked; 0: off "
                  "(overrides run.rt_priority; docs/realtime.md)")
      ->check(CLI::Range(0, 99));
  sub->callback([opt] { run_scenario(*opt); });
}

}  // namespace qcar::app
