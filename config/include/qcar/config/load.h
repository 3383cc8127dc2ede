#pragma once
// Loading and validating qcar parameter files (TOML).
//
// A parameter file is an overlay on the reference set (config/rig-parameters.toml):
// it may give only the keys it changes (`[passive]\nbody_mass = 260.0` is a
// whole file); every key it leaves out keeps the reference value. qcar's own
// optional sections ([model], [simulation], [effects]) and optional keys fall
// back to the documented defaults. Unknown keys and sections, wrong types and
// non-physical values throw ConfigError naming the file and the key.

#include <stdexcept>
#include <string>
#include <string_view>

#include "qcar/config/params.h"

namespace qcar::config {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Parameter presets: the NOTATION-table reference set, or that set with the
/// [paper_design] values substituted (kt, V and the input gain B[3]).
enum class Preset { Table, PaperDesign };

Preset preset_from_string(const std::string& s);  // "table" | "paper-design"

/// The reference set shipped with qcar (compiled into the binary from
/// config/rig-parameters.toml, so it works without any file on disk).
Params reference_params();

/// Loads and validates a parameter file: an overlay on the reference set
/// (parse_params_overlay).
Params load_params_file(const std::string& path);

/// Parses and validates a complete parameter set (every key of the
/// reference set; a missing key throws); `origin` names it in messages.
Params parse_params(std::string_view toml_text, const std::string& origin);

/// TOML text merged key by key over the reference set (tables merge, arrays
/// and values replace), then validated as a whole; `origin` names it.
Params parse_params_overlay(std::string_view toml_text, const std::string& origin);

/// `params` with the [paper_design] substitutions applied when preset is
/// PaperDesign (kt and V replaced; the linear model then uses input_gain).
Params apply_preset(Params params, Preset preset);

/// The file (or the reference set when `path` is empty) with the named
/// preset ("table" | "paper-design") applied: what every --params/--preset
/// pair of the command-line tools means. Throws ConfigError.
Params load_params(const std::string& path, const std::string& preset);

/// Writes `params` as a TOML file in the reference layout (all sections,
/// including [effects]); load_params_file reads it back unchanged.
std::string to_toml(const Params& params);

/// The reference file text compiled into the binary.
std::string_view reference_toml_text();

}  // namespace qcar::config
