// qcar-bridge: the hardware bridge - the rig node (qcar/rig/rig_node.h) with
// a rig behind the UDP rig link as its backend. On the DDS side exactly
// qcar-plant's topics and QoS (a controller cannot tell the two apart); on
// the other side docs/rig-link.md, with the rig as the master clock.
// Common options and exit codes: the node skeleton (qcar/idl/node.h).
#include <memory>

#include <fmt/format.h>

#include "qcar/security/secure.h"
#include "qcar/rig/rig_main.h"
#include "qcar/rig/udp_rig.h"

int main(int argc, char** argv) {
  namespace qi = qcar::idl;
  qi::NodeOptions defaults;
  defaults.name = "bridge";
  defaults.timing = "realtime";
  qi::Node node("qcar-bridge",
                "qcar-bridge - a rig behind the UDP rig link (docs/rig-link.md) as qcar-plant's DDS topics (reads "
                "qcar/road and qcar/command, publishes qcar/measurement, qcar/state, qcar/status, qcar/progress); "
                "--timing lockstep needs a rig that waits for each command (qcar-rig-emulator --timing lockstep)",
                qi::kDds | qi::kParams | qi::kPreset | qi::kRate | qi::kRig | qi::kName | qi::kQuiet, defaults);
  qcar::rig::PlantOptions o;
  o.backend = "bridge";
  std::string mode = "active", rig_link;
  double duration = -1;
  node.app().add_option("--rig-link", rig_link, "The rig's HOST:PORT (qcar-rig-emulator or a real rig)")->required();
  qcar::rig::add_rig_options(node.app(), o, mode, duration);
  qcar::security::SecureOptions sec;  // --secure DIR --identity NAME (docs/security.md); a bridge has the plant role
  qcar::security::add_secure_options(node.app(), sec);
  std::unique_ptr<qcar::rig::UdpRig> rig;
  return node.run(
      argc, argv,
      [&] {
        qcar::security::enable_security(sec, "plant", "qcar-bridge");
        qcar::rig::take_node_options(node.options(), o, mode, duration);
        rig = std::make_unique<qcar::rig::UdpRig>(rig_link, o.rig, o.params.simulation.control_rate);
      },
      [&] {
        return qcar::rig::run_rig_node(
            node, o, *rig, [&] { return rig->summary_json(); },
            [&] {
              const auto t = rig->link().timing();
              return fmt::format("{}; rig round trip p50 {:.0f} us p99 {:.0f} us, jitter p99 {:.0f} us",
                                 rig->describe(), t.rtt_p50_ns / 1e3, t.rtt_p99_ns / 1e3, t.jitter_p99_ns / 1e3);
            });
      });
}
