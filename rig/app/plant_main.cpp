// qcar-plant: the simulated 1/4-car rig as a DDS process - the rig node
// (rig_node.h) with the simulated rig as its backend. Common options and exit
// codes: the node skeleton (qcar/idl/node.h): 0 ok, 1 failure (a dead peer
// included: the message names it), 2 bad input, 130 stopped.
#include <fmt/format.h>

#include "qcar/security/secure.h"
#include "qcar/rig/rig_main.h"

int main(int argc, char** argv) {
  namespace qi = qcar::idl;
  qi::NodeOptions defaults;
  defaults.name = "plant";
  qi::Node node("qcar-plant",
                "qcar-plant - the simulated rig over Fast DDS (reads qcar/road and qcar/command, publishes "
                "qcar/measurement, qcar/state, qcar/status, qcar/progress)",
                qi::kDds | qi::kParams | qi::kPreset | qi::kRate | qi::kRig | qi::kName | qi::kQuiet, defaults);
  qcar::rig::PlantOptions o;
  std::string mode = "active";
  double duration = -1;
  qcar::rig::add_rig_options(node.app(), o, mode, duration);
  qcar::security::SecureOptions sec;  // --secure DIR --identity NAME (docs/security.md); a bridge has the plant role
  qcar::security::add_secure_options(node.app(), sec);
  return node.run(
      argc, argv,
      [&] {
        qcar::security::enable_security(sec, "plant", "qcar-plant");
        qcar::rig::take_node_options(node.options(), o, mode, duration);
      },
      [&] {
        qcar::plant::Rig rig(o.params, o.mode);
        qcar::loop::SimRig backend(rig);
        return qcar::rig::run_rig_node(node, o, backend, {}, {});
      });
}
