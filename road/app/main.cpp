// qcar-road: a road profile generator over Fast DDS (writes qcar/road a
// window ahead of the plant). Exit codes: 2 bad input, 1 failure;
// SIGINT/SIGTERM stop it cleanly.
#include <sys/prctl.h>

#include <csignal>
#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>

#include "qcar/security/secure.h"

#include "qcar/config/load.h"
#include "road_node.h"

int main(int argc, char** argv) {
  namespace qi = qcar::idl;
  CLI::App app{"qcar-road - road profile samples over Fast DDS"};
  qcar::road_app::RoadOptions o;
  std::string road = "step", params_file, preset = "table", profiles, transport = "shm", qos = "lockstep";
  double rate = 0;
  bool stay = false;
  app.add_option("--road", road, "step | iso:CLASS:KMH[:SEED] (e.g. iso:D:100:7)");
  app.add_option("--params", params_file, "Parameter file (default: the built-in reference set)");
  app.add_option("--preset", preset, "table | paper-design")->check(CLI::IsMember({"table", "paper-design"}));
  app.add_option("--domain", o.domain, "DDS domain id")->check(CLI::Range(0, 232));
  app.add_option("--qos", qos, "QoS set matching the plant's: lockstep | realtime | realtime_reliable")
      ->check(CLI::IsMember({"lockstep", "realtime", "realtime_reliable"}));
  app.add_option("--rate", rate, "Sample rate = control rate [Hz]")->check(CLI::PositiveNumber);
  app.add_option("--transport", transport, "shm | udp | datasharing")
      ->check(CLI::IsMember({"shm", "udp", "datasharing"}));
  app.add_option("--profiles", profiles, "QoS profiles XML");
  app.add_option("--rig", o.rig, "Rig id");
  app.add_option("--window", o.window, "Samples published ahead of the plant")->check(CLI::Range(1, 60));
  app.add_option("--name", o.name, "Process name in qcar/status");
  app.add_flag("--stay", stay, "Keep running when the plant finishes");
  qcar::security::SecureOptions sec;
  qcar::security::add_secure_options(app, sec);
  CLI11_PARSE(app, argc, argv);

  prctl(PR_SET_PDEATHSIG, SIGTERM);
  try {
    o.params = qcar::config::load_params(params_file, preset);
    if (rate > 0) o.params.simulation.control_rate = rate;
    o.spec = qcar::road::RoadSpec::parse(road);
    o.timing = qi::timing_from_string(qos);
    o.transport = qi::transport_from_string(transport);
    o.exit_when_plant_finishes = !stay;
    qcar::security::enable_security(sec, "road", "qcar-road");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "qcar-road: error: %s\n", e.what());
    return 2;
  }
  try {
    qi::install_stop_handlers();
    qi::load_profiles(qi::find_profiles_file(profiles));
    qcar::road_app::RoadNode node(o);
    const auto n = node.run();
    std::fprintf(stderr, "qcar-road (%s): %llu samples published\n", o.spec.to_string().c_str(),
                 static_cast<unsigned long long>(n));
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "qcar-road: error: %s\n", e.what());
    return 1;
  }
}
