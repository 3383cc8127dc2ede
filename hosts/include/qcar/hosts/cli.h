#pragma once
// `qcar hosts up|down|list`: registered on the `qcar` CLI (target
// qcar::hosts_cli, which alone links CLI11).
namespace CLI {
class App;
}

namespace qcar::hosts {

/// Adds the `hosts` subcommand group to `app`. Bad input throws
/// CLI::ValidationError (exit 2); failures throw HostsError (exit 1).
void add_hosts_command(CLI::App& app);

}  // namespace qcar::hosts
