#pragma once
// `qcar record info|export|cat|recover`: registered on the `qcar` CLI
// (target qcar::recorder_cli, which alone links CLI11).
namespace CLI {
class App;
}

namespace qcar::recorder {

/// Adds the `record` subcommand group to `app`. Callbacks throw
/// std::runtime_error with a clear message on failure.
void add_record_command(CLI::App& app);

}  // namespace qcar::recorder
