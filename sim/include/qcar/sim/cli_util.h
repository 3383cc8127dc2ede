#pragma once
// Helpers shared by the `qcar` subcommands.
#include <string>

#include <nlohmann/json.hpp>

#include "qcar/config/params.h"
#include "qcar/sim/closed_loop.h"

namespace qcar::sim {

/// --params FILE (or the built-in reference set when empty) with --preset
/// applied. A bad file or preset throws UsageError with the loader's message.
config::Params load_cli_params(const std::string& params_file, const std::string& preset);

nlohmann::json to_json(const ResponseMetrics& m);

/// Writes text to a file atomically (temporary + rename); throws naming the path.
void write_file_atomic(const std::string& path, const std::string& text);

}  // namespace qcar::sim
