#pragma once
// Provenance of a run: which parameter set (file, hash, the values that
// differ from the reference set), which qcar (version, commit). The
// controller's part (friction model, design set, gains) and the run's
// (scenario, road) are added by qcar::controller's provenance()
// (qcar/controller/provenance.h), which every writer of run data calls.
#include <string>
#include <utility>
#include <vector>

#include "qcar/config/params.h"

namespace qcar::config {

/// qcar's version (the CMake project version) and the git commit the build
/// was configured from ("unknown" outside a git checkout).
std::string qcar_version();
std::string qcar_commit();

/// A hash of the parameter set's values: "fnv1a64:" + 16 hex digits of the
/// FNV-1a 64 hash of to_toml(p) without its comment lines (so the file name
/// and the preset note do not change it; the values do).
std::string params_hash(const Params& p);

struct ParamDiff {
  std::string key;        ///< "passive.body_mass" (section.key)
  std::string value;      ///< TOML text of the set's value ("260")
  std::string reference;  ///< TOML text of the reference value
};

/// The keys whose values differ between `p` and `reference` (both in the
/// to_toml layout), in file order.
std::vector<ParamDiff> params_diff(const Params& p, const Params& reference);
/// Against the reference set with p's preset applied (what --params changed).
std::vector<ParamDiff> params_diff(const Params& p);

/// One line: "passive.body_mass = 260; friction.model = \"stribeck\"" ("" when none).
std::string diff_line(const std::vector<ParamDiff>& d);
/// The overlay TOML text that diff_line() describes (for parse_params_overlay):
/// the parameter set a recording ran with, rebuilt from its header.
std::string overlay_from_diff_line(const std::string& line);

}  // namespace qcar::config
