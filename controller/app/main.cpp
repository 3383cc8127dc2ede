// qcar-controller: a control law over Fast DDS (reads qcar/measurement,
// writes qcar/command with an ownership strength). Exit codes: 2 bad input,
// 1 failure; SIGINT/SIGTERM stop it cleanly.
#include <sys/prctl.h>

#include <csignal>
#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>

#include "controller_node.h"
#include "qcar/config/load.h"

int main(int argc, char** argv) {
  namespace qi = qcar::idl;
  CLI::App app{"qcar-controller - a control law over Fast DDS"};
  qcar::controller_app::ControllerOptions o;
  std::string params_file, preset = "table", profiles, transport = "shm", qos = "lockstep";
  double rate = 0;
  bool stay = false;
  std::string law_config;
  app.add_option("--law", o.law, "pa | passive | lqr | skyhook | groundhook | plugin:PATH.so")
      ->check([](const std::string& s) { return qcar::controller::law_name_error(s); });
  app.add_option("--law-config", law_config, "The law's config file (TOML numbers; docs/laws.md)");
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
  CLI11_PARSE(app, argc, argv);

  prctl(PR_SET_PDEATHSIG, SIGTERM);
  try {
    o.params = qcar::config::load_params(params_file, preset);
    if (rate > 0) o.params.simulation.control_rate = rate;
    o.timing = qi::timing_from_string(qos);
    o.transport = qi::transport_from_string(transport);
    o.exit_when_plant_finishes = !stay;
    // The law is built once here so that a plugin that does not load or a
    // bad law config is bad input (exit 2), named before any DDS starts.
    qcar::controller::make_law(o.law, o.params, law_config);
    o.law = qcar::controller::law_spec(o.law, law_config);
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
