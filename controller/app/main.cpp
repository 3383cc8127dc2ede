// qcar-controller: a control law over Fast DDS (reads qcar/measurement,
// writes qcar/command with an ownership strength). Common options and exit
// codes: the node skeleton (qcar/idl/node.h): 0 ok, 1 failure, 2 bad input,
// 130 stopped.
#include <cstdio>

#include "qcar/security/secure.h"

#include "controller_node.h"
#include "qcar/controller/law.h"
#include "qcar/config/load.h"
#include "qcar/idl/node.h"

int main(int argc, char** argv) {
  namespace qi = qcar::idl;
  qcar::controller_app::ControllerOptions o;
  qi::NodeOptions defaults;
  defaults.name = o.name;
  qi::Node node("qcar-controller", "qcar-controller - a control law over Fast DDS (reads qcar/measurement, writes "
                                   "qcar/command)",
                qi::kDds | qi::kParams | qi::kPreset | qi::kRate | qi::kRig | qi::kName | qi::kQuiet | qi::kLaw, defaults);
  bool stay = false;
  auto& app = node.app();
  qcar::security::SecureOptions sec;  // --secure DIR --identity NAME (docs/security.md)
  qcar::security::add_secure_options(app, sec);
  std::string law_config;
  // --law (and its alias --controller) as every tool spells it; the law's name is checked at once.
  app.get_option("--law")->check([](const std::string& s) { return qcar::controller::law_name_error(s); });
  app.add_option("--law-config", law_config, "The law's config file (TOML numbers; docs/laws.md)");
  app.add_option("--strength", o.strength, "Strength carried by every command: the plant applies the strongest answer in time")
      ->capture_default_str();
  app.add_option("--id", o.id, "Controller id sent with each command (default: the pid)");
  qi::add_run_end_options(app, o.dead_after, stay);
  const auto& c = node.options();
  return node.run(
      argc, argv,
      [&] {
        qcar::security::enable_security(sec, "controller", "qcar-controller");
        o.params = qcar::config::load_params(c.params, c.preset);
        if (c.rate > 0) o.params.simulation.control_rate = c.rate;
        o.timing = c.timing_mode();
        o.transport = c.transport_mode();
        o.domain = c.domain;
        o.rig = c.rig;
        o.name = c.name;
        o.exit_when_plant_finishes = !stay;
        o.quiet = c.quiet;
        o.law = c.law;
        // The law is built once here so that a plugin that does not load or a
        // bad law config is bad input (exit 2), named before any DDS starts.
        qcar::controller::make_law(o.law, o.params, law_config);
        o.law = qcar::controller::law_spec(o.law, law_config);
      },
      [&] {
        qcar::controller_app::ControllerNode cn(o);
        const auto r = cn.run();
        char line[256];
        std::snprintf(line, sizeof line, "(%s, strength %u): answered %llu, repeats %llu, rejected %llu", o.law.c_str(),
                      o.strength, static_cast<unsigned long long>(r.answered),
                      static_cast<unsigned long long>(r.repeats), static_cast<unsigned long long>(r.rejected_samples));
        node.note(line);
        return 0;
      });
}
