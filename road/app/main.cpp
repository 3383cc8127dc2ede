// qcar-road: a road profile generator over Fast DDS (writes qcar/road a
// window ahead of the plant). Common options and exit codes: the node
// skeleton (qcar/idl/node.h): 0 ok, 1 failure, 2 bad input, 130 stopped.
#include <cstdio>

#include "qcar/security/secure.h"

#include "qcar/config/load.h"
#include "qcar/idl/node.h"
#include "road_node.h"

int main(int argc, char** argv) {
  namespace qi = qcar::idl;
  qi::NodeOptions defaults;
  defaults.name = "road";
  qi::Node node("qcar-road", "qcar-road - road profile samples over Fast DDS (writes qcar/road, follows qcar/progress)",
                qi::kDds | qi::kParams | qi::kPreset | qi::kRate | qi::kRig | qi::kName | qi::kQuiet, defaults);
  qcar::road_app::RoadOptions o;
  std::string road = "step";
  bool stay = false;
  auto& app = node.app();
  qcar::security::SecureOptions sec;  // --secure DIR --identity NAME (docs/security.md)
  qcar::security::add_secure_options(app, sec);
  app.add_option("--road", road, "Road profile: step | iso:CLASS:KMH[:SEED] (e.g. iso:D:100:7)")->capture_default_str();
  app.add_option("--window", o.window, "Samples published ahead of the plant's progress")
      ->check(CLI::Range(1, 60))
      ->capture_default_str();
  qi::add_run_end_options(app, o.dead_after, stay);
  const auto& c = node.options();
  return node.run(
      argc, argv,
      [&] {
        qcar::security::enable_security(sec, "road", "qcar-road");
        o.params = qcar::config::load_params(c.params, c.preset);
        if (c.rate > 0) o.params.simulation.control_rate = c.rate;
        o.spec = qcar::road::RoadSpec::parse(road);
        o.timing = c.timing_mode();
        o.transport = c.transport_mode();
        o.domain = c.domain;
        o.rig = c.rig;
        o.name = c.name;
        o.exit_when_plant_finishes = !stay;
        o.quiet = c.quiet;
      },
      [&] {
        qcar::road_app::RoadNode rn(o);
        const auto n = rn.run();
        node.note(o.spec.to_string() + ": " + std::to_string(n) + " samples published");
        return 0;
      });
}
