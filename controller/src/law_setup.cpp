// LawSetup: the construction data of configurable laws (see law_setup.h).
#include "qcar/controller/law_setup.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <stdexcept>

#include <fmt/format.h>
#include <toml.hpp>

#include "qcar/plant/linear_model.h"

namespace qcar::controller {

std::vector<std::pair<std::string, double>> read_law_config(const std::string& path) {
  std::vector<std::pair<std::string, double>> out;
  if (path.empty()) return out;
  if (!std::filesystem::is_regular_file(path))
    throw std::invalid_argument(fmt::format("law config {}: cannot open the file", path));
  toml::value root;
  try {
    root = toml::parse(path);
  } catch (const std::exception& e) {
    throw std::invalid_argument(fmt::format("law config {}: not valid TOML: {}", path, e.what()));
  }
  if (!root.is_table()) throw std::invalid_argument(fmt::format("law config {}: not a TOML table", path));
  for (const auto& [k, v] : root.as_table()) {
    double x;
    if (v.is_floating()) x = v.as_floating();
    else if (v.is_integer()) x = static_cast<double>(v.as_integer());
    else throw std::invalid_argument(fmt::format("law config {}: key '{}': must be a number", path, k));
    if (!std::isfinite(x)) throw std::invalid_argument(fmt::format("law config {}: key '{}': must be finite", path, k));
    out.emplace_back(k, x);
  }
  std::sort(out.begin(), out.end());  // deterministic order (TOML tables are unordered)
  return out;
}

LawSetup::LawSetup(const config::Params& p, const std::string& law_config) : path_(law_config) {
  for (auto& [k, v] : read_law_config(law_config)) {
    keys_.push_back(k);
    params_.push_back({nullptr, v});
  }
  for (std::size_t i = 0; i < keys_.size(); ++i) params_[i].key = keys_[i].c_str();
  init_.abi_version = QCAR_LAW_ABI_VERSION;
  init_.control_period = 1.0 / p.simulation.control_rate;
  init_.voltage_limit = p.servovalve.voltage_limit;
  const plant::ActiveLinearModel m = plant::active_linear_model(p);
  for (int r = 0; r < 5; ++r) {
    for (int c = 0; c < 5; ++c) init_.A[5 * r + c] = m.A(r, c);
    init_.B[r] = m.B(r);
  }
  init_.body_mass = p.passive.body_mass;
  init_.wheel_mass = p.passive.wheel_mass + (p.model.add_tyre_mass ? p.passive.tyre_mass : 0.0);
  init_.spring_stiffness = p.passive.spring_stiffness;
  init_.tyre_stiffness = p.passive.tyre_stiffness;
  init_.cos_alpha = std::cos(p.actuator.angle * std::numbers::pi / 180.0);
  init_.params = params_.data();
  init_.n_params = params_.size();
  init_.config_path = path_.c_str();
}

}  // namespace qcar::controller
