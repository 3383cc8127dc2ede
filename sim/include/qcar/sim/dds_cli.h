#pragma once
// `qcar` subcommands of the DDS co-simulation (issue 3): `qcar run` launches
// the plant, road and controller processes of a scenario on a private
// domain; `qcar latency` measures the loop against a bare Fast DDS
// ping-pong and a raw UDP floor.
namespace CLI {
class App;
}

namespace qcar::sim {

void add_run_command(CLI::App& app);
void add_latency_command(CLI::App& app);

}  // namespace qcar::sim
