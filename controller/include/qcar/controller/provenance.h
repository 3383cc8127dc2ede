#pragma once
// provenance(): what ran, for every place a run leaves data (summary.json,
// the signals.csv header, the MCAP "qcar.provenance" metadata record):
// parameter set (file, hash, the values that differ from the reference set),
// preset, friction model, the control law with its design set and gains,
// scenario, road, qcar version and commit. `qcar simulate`, `qcar run` and
// qcar-plant call the same function, so the keys are the same everywhere.
//
//   auto prov = qcar::controller::provenance(params, {.params_file = file, .preset = "table", .law = "pa",
//                                                     .scenario = "default", .road = "step"});
//   for (const auto& [k, v] : prov) csv.metadata[k] = v;        // "# params_hash: fnv1a64:..."
//   json["provenance"] = provenance_json(prov);                 // in qcar::sim (nlohmann), or by hand
#include <string>
#include <utility>
#include <vector>

#include "qcar/config/params.h"

namespace qcar::controller {

struct RunDescription {
  std::string params_file;       ///< as given to --params; empty: the built-in reference set
  std::string preset = "table";  ///< table | paper-design
  std::string law = "pa";        ///< pa | passive | ... (the controller that ran; "" when none)
  std::string scenario;          ///< scenario name (and origin), if any
  std::string road;              ///< road spec ("step", "iso:D:100:7")
};

/// Ordered (key, value) pairs; every key and value is one line without ':'
/// in the key (measured-data metadata rules). Keys:
///   qcar_version, qcar_commit, params_file, params_hash, params_differs
///   ("section.key = value; ..." against the reference set with the same
///   preset; "" when none), preset, friction_model, controller_law,
///   controller_design_set (pa only: paper_design | table), controller_gains
///   (pa only: the K the law applies, "[K1, K2, K3, K4, K5]" with %.17g),
///   scenario, road.
using Provenance = std::vector<std::pair<std::string, std::string>>;
Provenance provenance(const config::Params& params, const RunDescription& run);

/// The value of `key` in `p`, or "" when absent.
std::string provenance_value(const Provenance& p, const std::string& key);

}  // namespace qcar::controller
