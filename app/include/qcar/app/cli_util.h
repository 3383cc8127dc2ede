#pragma once
// JSON of the in-process run figures, shared by the `qcar` subcommands.
#include <nlohmann/json.hpp>

#include "qcar/sim/closed_loop.h"

namespace qcar::app {

nlohmann::json to_json(const sim::ResponseMetrics& m);

}  // namespace qcar::app
