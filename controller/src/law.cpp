// Control laws (see law.h).
#include "qcar/controller/law.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "qcar/controller/hook_laws.h"
#include "qcar/controller/law_setup.h"
#include "qcar/controller/lqr.h"
#include "qcar/controller/plugin_law.h"
#include "qcar/controller/pole_assignment.h"

namespace qcar::controller {

PoleAssignmentLaw::PoleAssignmentLaw(const std::array<double, 5>& K, double limit) : K_(K), limit_(limit) {
  if (!(limit > 0) || std::isnan(limit))
    throw std::invalid_argument(fmt::format("PoleAssignmentLaw: command limit {} V must be > 0", limit));
  for (double k : K)
    if (!std::isfinite(k)) throw std::invalid_argument("PoleAssignmentLaw: gains must be finite");
}

Command PoleAssignmentLaw::update(const Measurement& m) {
  // x = [Xb', Xw', Fhyd, Xb - Xw, Xw - Xr] (eq. 35)
  const std::array<double, 5> x{m.vb, m.vw, m.fhyd, m.xb - m.xw, m.xw - m.xr};
  double ea = 0;
  for (int i = 0; i < 5; ++i) ea -= K_[i] * x[i];  // eq. 36: ea = -K x
  return {m.seq, m.t, std::clamp(ea, -limit_, limit_)};  // the D/A range
}

namespace {
constexpr const char* kPluginPrefix = "plugin:";
bool is_plugin(const std::string& name) { return name.rfind(kPluginPrefix, 0) == 0; }
}  // namespace

std::string law_name_error(const std::string& name) {
  if (name == "pa" || name == "passive" || name == "lqr" || name == "skyhook" || name == "groundhook") return {};
  if (is_plugin(name)) {
    if (name.size() == std::string(kPluginPrefix).size()) return "plugin: needs a library, plugin:PATH.so";
    return {};
  }
  return fmt::format("unknown controller \"{}\" (expected pa, passive, lqr, skyhook, groundhook or plugin:PATH.so)", name);
}

std::unique_ptr<ControlLaw> make_law(const std::string& name, const config::Params& params,
                                     const std::string& law_config) {
  if (auto why = law_name_error(name); !why.empty()) throw std::invalid_argument("make_law: " + why);
  if (name == "pa" || name == "passive") {
    if (!law_config.empty())
      throw std::invalid_argument(fmt::format("make_law: the {} law takes no law config (given {})", name, law_config));
    if (name == "pa")
      return std::make_unique<PoleAssignmentLaw>(design_for_law(params).K, params.servovalve.voltage_limit);
    return std::make_unique<PassiveLaw>();
  }
  if (is_plugin(name))
    return std::make_unique<PluginLaw>(name.substr(std::string(kPluginPrefix).size()), params, law_config);
  const LawSetup setup(params, law_config);
  if (name == "lqr") return std::make_unique<LqrLaw>(design_lqr(setup).K, params.servovalve.voltage_limit);
  return std::make_unique<HookLaw>(name == "skyhook" ? HookLaw::Kind::Skyhook : HookLaw::Kind::Groundhook, setup);
}

std::pair<std::string, std::string> split_law_spec(const std::string& spec) {
  // "NAME@CONFIG.toml": the last '@' followed by a name ending in .toml.
  const auto at = spec.rfind('@');
  if (at != std::string::npos && at > 0 && spec.size() > at + 6 && spec.compare(spec.size() - 5, 5, ".toml") == 0)
    return {spec.substr(0, at), spec.substr(at + 1)};
  return {spec, {}};
}

std::string law_spec(const std::string& name, const std::string& law_config) {
  return law_config.empty() ? name : name + "@" + law_config;
}

std::unique_ptr<ControlLaw> make_law(const std::string& spec, const config::Params& params) {
  const auto [name, cfg] = split_law_spec(spec);
  return make_law(name, params, cfg);
}

}  // namespace qcar::controller
