// qcar: one executable, one subcommand per job. Parses arguments, runs,
// maps exceptions to exit codes (2 = bad input, 1 = failure), stops on
// SIGINT/SIGTERM through the commands that run for long.
#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "qcar/cli/cli.h"
#include "qcar/app/commands.h"
#include "qcar/campaign/cli.h"
#include "qcar/diagnose/cli.h"
#include "qcar/hosts/cli.h"
#include "qcar/recorder/cli.h"
#include "qcar/app/commands.h"
#include "qcar/security/cli.h"

int main(int argc, char** argv) {
  CLI::App app{"qcar - 1/4-car active-suspension rig: simulation, PA design, DDS co-simulation"};
  app.require_subcommand(1);
  app.set_help_all_flag("--help-all", "Help for every subcommand");

  qcar::app::add_design_command(app);
  qcar::app::add_simulate_command(app);
  qcar::app::add_paper_command(app);
  qcar::app::add_run_command(app);
  qcar::app::add_latency_command(app);
  qcar::app::add_compare_laws_command(app);
  qcar::recorder::add_record_command(app);
  qcar::diagnose::add_diagnose_command(app);
  qcar::security::add_keys_command(app);
  qcar::hosts::add_hosts_command(app);
  qcar::campaign::add_campaign_command(app);
  // Commands of the other libraries register here (one line each).

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // Help and version exit 0; every other parse or validation error is bad input.
    return app.exit(e) == 0 ? 0 : 2;
  } catch (const qcar::cli::UsageError& e) {
    std::fprintf(stderr, "qcar: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "qcar: error: %s\n", e.what());
    return 1;
  }
  return qcar::cli::exit_code();
}
