#pragma once
// `qcar keys init|add|info`: the keystore on the `qcar` CLI (target
// qcar::security, which links CLI11 for this and for --secure/--identity).
namespace CLI {
class App;
}

namespace qcar::security {

/// Adds the `keys` subcommand group to `app`. Bad input (an existing
/// keystore, a missing CA, an unknown role, an unreadable file) throws
/// CLI::ValidationError (exit 2) naming the file and the reason.
void add_keys_command(CLI::App& app);

}  // namespace qcar::security
