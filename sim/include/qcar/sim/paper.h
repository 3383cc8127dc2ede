#pragma once
// `qcar paper`: the paper's published comparisons, reproduced side by side
// with its printed values:
//   * the appendix (PA design steps) with the paper-design preset;
//   * Table III: passive vs PA-active under the step input, general
//     friction (eq. 9) on as in the paper;
//   * Table IV: dominant natural frequency and damping ratio of both, peak
//     hydraulic force;
//   * section 9: random road at 50, 100, 150 km/h (RMS body acceleration
//     and suspension travel), passive vs active.
// Each row carries qcar's figure, the paper's, the relative difference and,
// where they differ, why.

#include <nlohmann/json.hpp>

#include "qcar/config/params.h"

namespace qcar::sim {

struct PaperOptions {
  char iso_class = 'E';        ///< section 9's "very poor" road
  std::uint64_t seed = 1;
  double tolerance = 0.05;     ///< relative difference reported as "agrees"
};

/// Runs every comparison; `params` is the table set (presets applied inside).
nlohmann::json reproduce_paper(const config::Params& params, const PaperOptions& options);

/// Human-readable rendering of reproduce_paper's result.
std::string render_paper_text(const nlohmann::json& report);

}  // namespace qcar::sim
