#pragma once
// The JSON contract of `qcar diagnose --json` (issue 5, item 6):
//   verdict; baseline {rms, noise_floor, whiteness_p} per channel;
//   causes ranked best first, each {name, params, statistic, gain_pct, evidence};
//   extended_model {effects, params}; gain {rms_before, rms_after,
//   improvement_pct} per channel and segment (the held-out part).
// Extra keys (candidates, regions, timing) are additions, never renames.

#include <string>

#include "qcar/diagnose/diagnose.h"

namespace qcar::diagnose {

/// The result as JSON text (2-space indent).
std::string to_json(const Result& r);

}  // namespace qcar::diagnose
