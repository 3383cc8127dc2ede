// qcar-bridge: the hardware bridge - the rig node (plant/app/rig_node.h) with
// a rig behind the UDP rig link as its backend. On the DDS side exactly
// qcar-plant's topics and QoS (a controller cannot tell the two apart); on
// the other side docs/rig-link.md, with the rig as the master clock.
// Exit codes: 2 bad input, 1 failure, 3 a peer died, 130 stopped.
#include <sys/prctl.h>

#include <csignal>
#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>

#include "qcar/config/load.h"
#include "rig_node.h"
#include "udp_rig.h"

int main(int argc, char** argv) {
  namespace qi = qcar::idl;
  CLI::App app{"qcar-bridge - a rig behind the UDP rig link (docs/rig-link.md) as qcar-plant's DDS topics "
               "(reads qcar/road and qcar/command, publishes qcar/measurement, qcar/state, qcar/status, qcar/progress)"};
  std::string rig_link, mode = "active", params_file, preset = "table", profiles, transport = "shm", timing = "realtime";
  int domain = 0;
  double rate = 0, duration = -1;
  qcar::plant_app::PlantOptions o;
  o.name = "bridge";
  o.backend = "bridge";
  app.add_option("--rig-link", rig_link, "The rig's HOST:PORT (qcar-rig-emulator or a real rig)")->required();
  app.add_option("--mode", mode, "passive | active (what the rig is)")->check(CLI::IsMember({"passive", "active"}))->capture_default_str();
  app.add_option("--params", params_file, "Parameter file (control rate, voltage limit; default: the reference set)");
  app.add_option("--preset", preset, "table | paper-design")->check(CLI::IsMember({"table", "paper-design"}))->capture_default_str();
  app.add_option("--domain", domain, "DDS domain id")->check(CLI::Range(0, 232))->capture_default_str();
  app.add_option("--timing", timing,
                 "realtime (the rig's clock paces the loop) | realtime_reliable | lockstep (a rig emulator in "
                 "--timing lockstep, which waits for each command)")
      ->check(CLI::IsMember({"lockstep", "realtime", "realtime_reliable"}))
      ->capture_default_str();
  app.add_option("--rate", rate, "Control rate [Hz] (asked of the rig; default: simulation.control_rate)")->check(CLI::PositiveNumber);
  app.add_option("--duration", duration, "Run length [s] (default: the step road's duration)");
  app.add_option("--transport", transport, "shm | udp | datasharing")
      ->check(CLI::IsMember({"shm", "udp", "datasharing"}))
      ->capture_default_str();
  app.add_option("--profiles", profiles, "QoS profiles XML (default: $QCAR_PROFILES or ../share/qcar/qcar_profiles.xml)");
  app.add_option("--rig", o.rig, "Rig id (the key of every per-rig topic, and the rig link's rig field)")->capture_default_str();
  app.add_option("--name", o.name, "Process name in qcar/status")->capture_default_str();
  app.add_option("--budget", o.command_budget, "Part of a period a command may take")->check(CLI::Range(0.05, 1.0))->capture_default_str();
  app.add_option("--fallback-after", o.fallback_after, "[s] without commands before ua = 0")->check(CLI::PositiveNumber)->capture_default_str();
  app.add_option("--out", o.out_csv, "Write the signals (measured-data CSV) at the end");
  app.add_option("--summary", o.summary_json, "Write counters, link counters and round trip (JSON) at the end");
  app.add_option("--timing-csv", o.timing_csv, "Write raw per-period timestamps (CSV) at the end");
  CLI11_PARSE(app, argc, argv);

  prctl(PR_SET_PDEATHSIG, SIGTERM);
  try {
    o.params = qcar::config::load_params(params_file, preset);
    if (rate > 0) o.params.simulation.control_rate = rate;
    o.mode = qcar::plant::mode_from_string(mode);
    o.domain = domain;
    o.timing = qi::timing_from_string(timing);
    o.transport = qi::transport_from_string(transport);
    o.duration = duration > 0 ? duration : o.params.step_road.duration;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "qcar-bridge: error: %s\n", e.what());
    return 2;
  }
  std::unique_ptr<qcar::bridge_app::UdpRig> rig;
  try {
    rig = std::make_unique<qcar::bridge_app::UdpRig>(rig_link, o.rig, o.params.simulation.control_rate);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "qcar-bridge: error: --rig-link %s: %s\n", rig_link.c_str(), e.what());
    return 2;
  }
  try {
    qi::install_stop_handlers();
    qi::load_profiles(qi::find_profiles_file(profiles));
    qcar::plant_app::PlantResult r;
    {
      qcar::plant_app::RigNode node(o, *rig);
      r = node.run();
    }
    qcar::plant_app::write_outputs(o, r, rig->summary_json());
    const auto& c = r.counters;
    const auto t = rig->link().timing();
    std::fprintf(stderr,
                 "qcar-bridge: %s: %llu periods in %.3f s, commands late %llu, missing %llu, fallback periods %llu; "
                 "%s; rig round trip p50 %.0f us p99 %.0f us, jitter p99 %.0f us\n",
                 r.interrupted ? "stopped" : "finished", static_cast<unsigned long long>(c.periods), c.wall_s,
                 static_cast<unsigned long long>(c.late_commands), static_cast<unsigned long long>(c.missing_commands),
                 static_cast<unsigned long long>(c.fallback_periods), rig->describe().c_str(), t.rtt_p50_ns / 1e3,
                 t.rtt_p99_ns / 1e3, t.jitter_p99_ns / 1e3);
    return r.interrupted ? 130 : 0;
  } catch (const qcar::loop::PeerLost& e) {
    std::fprintf(stderr, "qcar-bridge: error: %s\n", e.what());
    return 3;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "qcar-bridge: error: %s\n", e.what());
    return 1;
  }
}
