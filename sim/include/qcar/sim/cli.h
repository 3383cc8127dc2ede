#pragma once
// Registration of `qcar` subcommands. Each registers its options and a
// callback; a callback throws UsageError for bad input (exit 2) and any
// other exception for a failure (exit 1), or sets a non-zero exit code.
#include <stdexcept>

namespace CLI {
class App;
}

namespace qcar::sim {

class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

void add_design_command(CLI::App& app);
void add_simulate_command(CLI::App& app);
void add_paper_command(CLI::App& app);
void add_compare_laws_command(CLI::App& app);

void set_exit_code(int code);
int exit_code();

}  // namespace qcar::sim
