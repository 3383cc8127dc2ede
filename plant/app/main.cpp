// qcar-plant: the simulated 1/4-car rig as a DDS process - the rig node
// (rig_node.h) with the simulated rig as its backend.
// Parses arguments, loads the XML profiles, runs, maps exceptions to exit
// codes (2 = bad input, 1 = failure, 3 = a peer died, 130 = stopped),
// stops cleanly on SIGINT/SIGTERM.
#include <sys/prctl.h>

#include <csignal>
#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>

#include "qcar/config/load.h"
#include "rig_node.h"

int main(int argc, char** argv) {
  namespace qi = qcar::idl;
  CLI::App app{"qcar-plant - the simulated rig over Fast DDS (reads qcar/road and qcar/command, "
               "publishes qcar/measurement, qcar/state, qcar/status, qcar/progress)"};
  std::string mode = "active", params_file, preset = "table", profiles, transport = "shm", timing = "lockstep";
  int domain = 0;
  double rate = 0, duration = -1;
  qcar::plant_app::PlantOptions o;
  app.add_option("--mode", mode, "passive | active")->check(CLI::IsMember({"passive", "active"}))->capture_default_str();
  app.add_option("--params", params_file, "Parameter file (default: the built-in reference set)");
  app.add_option("--preset", preset, "table | paper-design")->check(CLI::IsMember({"table", "paper-design"}))->capture_default_str();
  app.add_option("--domain", domain, "DDS domain id")->check(CLI::Range(0, 232))->capture_default_str();
  app.add_option("--timing", timing,
                 "lockstep (advance when the command answering the measurement has arrived) | realtime (paced by "
                 "the wall clock, holding the latest command) | realtime_reliable (real time, reliable QoS)")
      ->check(CLI::IsMember({"lockstep", "realtime", "realtime_reliable"}))
      ->capture_default_str();
  app.add_option("--rate", rate, "Control rate [Hz] (default: simulation.control_rate, 1000)")->check(CLI::PositiveNumber);
  app.add_option("--duration", duration, "Run length [s] (default: the step road's duration)");
  app.add_option("--transport", transport, "shm | udp | datasharing")
      ->check(CLI::IsMember({"shm", "udp", "datasharing"}))
      ->capture_default_str();
  app.add_option("--profiles", profiles, "QoS profiles XML (default: $QCAR_PROFILES or ../share/qcar/qcar_profiles.xml)");
  app.add_option("--rig", o.rig, "Rig id (the key of every per-rig topic)")->capture_default_str();
  app.add_option("--name", o.name, "Process name in qcar/status")->capture_default_str();
  app.add_option("--budget", o.command_budget, "Real time: part of a period a command may take")
      ->check(CLI::Range(0.05, 1.0))
      ->capture_default_str();
  app.add_option("--fallback-after", o.fallback_after, "Real time: [s] without commands before ua = 0")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--progress-every", o.progress_every,
                 "Periods between two qcar/progress samples (the road's flow control); default 30 in lockstep, 1 in "
                 "real time")
      ->check(CLI::Range(1, 1000));
  app.add_option("--out", o.out_csv, "Write the signals (measured-data CSV) at the end");
  app.add_option("--summary", o.summary_json, "Write counters and timing (JSON) at the end");
  app.add_option("--timing-csv", o.timing_csv, "Write raw per-period timestamps (CSV) at the end");
  CLI11_PARSE(app, argc, argv);

  prctl(PR_SET_PDEATHSIG, SIGTERM);  // never outlive a launching `qcar run`
  try {
    o.params = qcar::config::load_params(params_file, preset);
    if (rate > 0) o.params.simulation.control_rate = rate;
    o.mode = qcar::plant::mode_from_string(mode);
    o.domain = domain;
    o.timing = qi::timing_from_string(timing);
    o.transport = qi::transport_from_string(transport);
    o.duration = duration > 0 ? duration : o.params.step_road.duration;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "qcar-plant: error: %s\n", e.what());
    return 2;
  }
  try {
    qi::install_stop_handlers();
    qi::load_profiles(qi::find_profiles_file(profiles));
    qcar::plant_app::PlantResult r;
    {
      qcar::plant::Rig rig(o.params, o.mode);
      qcar::loop::SimRig backend(rig);
      qcar::plant_app::RigNode node(o, backend);
      r = node.run();
    }
    qcar::plant_app::write_outputs(o, r);
    const auto& c = r.counters;
    std::fprintf(stderr,
                 "qcar-plant: %s: %llu periods in %.3f s (%.0f steps/s), commands late %llu, missing %llu, "
                 "fallback periods %llu, rejected samples %llu\n",
                 r.interrupted ? "stopped" : "finished", static_cast<unsigned long long>(c.periods), c.wall_s,
                 c.wall_s > 0 ? c.periods / c.wall_s : 0.0, static_cast<unsigned long long>(c.late_commands),
                 static_cast<unsigned long long>(c.missing_commands), static_cast<unsigned long long>(c.fallback_periods),
                 static_cast<unsigned long long>(c.rejected_samples));
    return r.interrupted ? 130 : 0;
  } catch (const qcar::loop::PeerLost& e) {
    std::fprintf(stderr, "qcar-plant: error: %s\n", e.what());
    return 3;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "qcar-plant: error: %s\n", e.what());
    return 1;
  }
}
