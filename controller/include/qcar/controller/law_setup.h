#pragma once
// What every configurable law is given at construction: the SDK's
// qcar_law_init (control period, D/A range, the linear model of eq. 35, rig
// constants) and the numbers of its config file. Built-in laws (lqr,
// skyhook, groundhook) and plugins are constructed from the same LawSetup.
//
// Law config file (TOML): top-level numbers only, e.g.
//   q_vb = 1e4
//   r = 0.01
// Anything else (a string, a table, an array) is an error naming the file and
// the key; which keys a law knows is the law's business (it names the first
// unknown one).
#include <string>
#include <vector>

#include "qcar/config/params.h"
#include "qcar/sdk/law.h"

namespace qcar::controller {

class LawSetup {
 public:
  /// Throws std::invalid_argument naming the file (and key) when the config
  /// cannot be read or holds anything but numbers.
  LawSetup(const config::Params& params, const std::string& law_config);
  LawSetup(const LawSetup&) = delete;
  LawSetup& operator=(const LawSetup&) = delete;

  /// Valid while this object lives.
  const qcar_law_init& init() const { return init_; }
  const std::string& config_path() const { return path_; }

 private:
  std::string path_;
  std::vector<std::string> keys_;
  std::vector<qcar_law_param> params_;
  qcar_law_init init_{};
};

/// The numbers of a law config file, sorted by key ("" : none).
std::vector<std::pair<std::string, double>> read_law_config(const std::string& path);

}  // namespace qcar::controller
