// provenance() (provenance.h).
#include "qcar/controller/provenance.h"

#include <fmt/format.h>

#include "qcar/config/load.h"
#include "qcar/config/provenance.h"
#include "qcar/controller/pole_assignment.h"

namespace qcar::controller {

Provenance provenance(const config::Params& params, const RunDescription& run) {
  Provenance p;
  p.emplace_back("qcar_version", config::qcar_version());
  p.emplace_back("qcar_commit", config::qcar_commit());
  p.emplace_back("params_file", run.params_file.empty() ? std::string("built-in reference set") : run.params_file);
  p.emplace_back("params_hash", config::params_hash(params));
  p.emplace_back("params_differs", config::diff_line(config::params_diff(params)));
  p.emplace_back("preset", run.preset);
  p.emplace_back("friction_model", config::to_string(params.friction.model));
  p.emplace_back("controller_law", run.law);
  if (run.law == "pa") {
    p.emplace_back("controller_design_set",
                   params.pole_assignment.design_set == config::DesignSet::PaperDesign ? "paper_design" : "table");
    const auto K = design_for_law(params).K;
    p.emplace_back("controller_gains", fmt::format("[{:.17g}, {:.17g}, {:.17g}, {:.17g}, {:.17g}]", K[0], K[1], K[2],
                                                   K[3], K[4]));
  }
  if (!run.scenario.empty()) p.emplace_back("scenario", run.scenario);
  if (!run.road.empty()) p.emplace_back("road", run.road);
  return p;
}

std::string provenance_value(const Provenance& p, const std::string& key) {
  for (const auto& [k, v] : p)
    if (k == key) return v;
  return {};
}

}  // namespace qcar::controller
