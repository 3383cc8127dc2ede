// qcar-controller: a control law over Fast DDS (reads qcar/measurement,
// writes qcar/command with an ownership strength). Exit codes: 2 bad input,
// 1 failure; SIGINT/SIGTERM stop it cleanly.
#include <sys/prctl.h>

#include <csignal>
#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>

#include "qcar/security/secure.h"

#include "controller_node.h"
#include "qcar/config/load.h"

int main(int argc, char** argv) {
  namespace qi = qcar::idl;
  CLI::App app{"qcar-controller - a control law over Fast DDS"};
  qcar::controller_app::ControllerOptions o;
  std::string params_file, preset = "table", profiles, transport = "shm", qos = "lockstep";
  double rate = 0;
  bool stay = false;
  app.add_option("--law", o.law, "pa | passive")->check(CLI::IsMember({"pa", "passive"}));
  app.add_option("--strength", o.strength, "Ownership strength on qcar/command (the strongest live controller wins)");
  app.add_option("--id", o.id, "Controller id sent with each command (default: the pid)");
  app.add_option("--params", params_file, "Parameter file (default: the built-in reference set)");
  app.add_option("--preset", preset, "table | paper-design")->check(CLI::IsMember({"table", "paper-design"}));
  app.add_option("--domain", o.domain, "DDS domain id")->check(CLI::Range(0, 232));
  app.add_option("--qos", qos, "QoS set matching the plant's: lockstep | realtime | realtime_reliable")
      ->check(CLI::IsMember({"lockstep", "realtime", "realtime_reliable"}));
  app.add_option("--rate", rate, "Control rate [Hz] (sets the deadline in real time)")->check(CLI::PositiveNumber);
  app.add_option("--transport", transport, "shm | udp | datasharing")
      ->check(CLI::IsMember({"shm", "udp", "datasharing"}));
  app.add_option("--profiles", profiles, "QoS profiles XML");
  app.add_option("--rig", o.rig, "Rig id");
  app.add_option("--name", o.name, "Process name in qcar/status");
  app.add_flag("--stay", stay, "Keep running when the plant finishes");
  qcar::security::SecureOptions sec;
  qcar::security::add_secure_options(app, sec);
  CLI11_PARSE(app, argc, argv);

  prctl(PR_SET_PDEATHSIG, SIGTERM);
  try {
    o.params = qcar::config::load_params(params_file, preset);
    if (rate > 0) o.params.simulation.control_rate = rate;
    o.timing = qi::timing_from_string(qos);
    o.transport = qi::transport_from_string(transport);
    o.exit_when_plant_finishes = !stay;
    qcar::security::enable_security(sec, "controller", "qcar-controller");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "qcar-controller: error: %s\n", e.what());
    return 2;
  }
  try {
    qi::install_stop_handlers();
    qi::load_profiles(qi::find_profiles_file(profiles));
    qcar::controller_app::ControllerNode node(o);
    const auto c = node.run();
    std::fprintf(stderr, "qcar-controller (%s, strength %u): answered %llu, repeats %llu, rejected %llu\n",
                 o.law.c_str(), o.strength, static_cast<unsigned long long>(c.answered),
                 static_cast<unsigned long long>(c.repeats), static_cast<unsigned long long>(c.rejected_samples));
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "qcar-controller: error: %s\n", e.what());
    return 1;
  }
}
