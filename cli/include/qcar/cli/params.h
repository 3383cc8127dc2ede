#pragma once
// The parameter set a tool's --params FILE and --preset name.
#include <string>

#include "qcar/config/params.h"

namespace qcar::cli {

/// --params FILE (the built-in reference set when empty) with --preset applied.
/// A bad file or preset throws UsageError with the loader's message.
config::Params load_params(const std::string& params_file, const std::string& preset);

}  // namespace qcar::cli
