#pragma once
// The `qcar` subcommands of this folder. Each registers its options and a
// callback; a callback throws cli::UsageError for bad input (exit 2) and any
// other exception for a failure (exit 1), or sets a non-zero exit code
// (cli::set_exit_code). The other libraries' commands (record, diagnose,
// keys, hosts) register from their own folders.
#include "qcar/cli/cli.h"

namespace CLI {
class App;
}

namespace qcar::app {

using cli::set_exit_code;
using cli::UsageError;
using cli::write_file_atomic;

void add_design_command(CLI::App& app);
void add_simulate_command(CLI::App& app);
void add_paper_command(CLI::App& app);
void add_compare_laws_command(CLI::App& app);
/// `qcar run`: a scenario's plant, road and controller processes on a private domain.
void add_run_command(CLI::App& app);
/// `qcar latency`: the loop against a bare Fast DDS ping-pong and a raw UDP floor.
void add_latency_command(CLI::App& app);

}  // namespace qcar::app
