#pragma once
// Control laws: pure functions of what the rig's sensors give.
//
//   Command update(const Measurement&)   - no I/O, no clock of its own.
//
// The same law runs in `qcar simulate` (in-process), in `qcar-controller`
// (over DDS, against the simulated plant or a hardware bridge) and in replay.
//
// PA law (eq. 36): ea = -K x, x = [Xb', Xw', Fhyd, Xb - Xw, Xw - Xr],
// limited to +-voltage_limit (the D/A range).

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>

#include "qcar/config/params.h"
#include "qcar/plant/rig.h"

namespace qcar::controller {

/// What the controller is given each control period: the rig's sensors at
/// t_k with the period index k (seq) - the one sample type of the loop
/// (plant::Sensors, SI units); a law reads what it needs of it.
using Measurement = plant::Sensors;

struct Command {
  std::uint64_t seq = 0;  ///< the measurement it answers
  double t = 0;           ///< that measurement's time [s]
  double ua = 0;          ///< servovalve command [V]
  /// The law's own answer was refused (non-finite, from a plugin): ua is the
  /// fallback 0 V instead, never the refused value (plugin_law.h).
  bool refused = false;
};

class ControlLaw {
 public:
  virtual ~ControlLaw() = default;
  virtual Command update(const Measurement& m) = 0;
  virtual std::string name() const = 0;
};

/// ea = -K x, limited to +-limit.
class PoleAssignmentLaw final : public ControlLaw {
 public:
  PoleAssignmentLaw(const std::array<double, 5>& K, double limit);
  Command update(const Measurement& m) override;
  std::string name() const override { return "pa"; }
  const std::array<double, 5>& gains() const { return K_; }

 private:
  std::array<double, 5> K_;
  double limit_;
};

/// Zero command: the valve at null (the passive comparison, and the safe fallback).
class PassiveLaw final : public ControlLaw {
 public:
  Command update(const Measurement& m) override { return {m.seq, m.t, 0.0}; }
  std::string name() const override { return "passive"; }
};

/// "pa" (gains designed per params.pole_assignment.design_set, convention 12),
/// "passive", "lqr" (lqr.h), "skyhook", "groundhook" (hook_laws.h) or
/// "plugin:PATH.so" (plugin_law.h), configured by the TOML file `law_config`
/// ("" = the law's defaults; pa and passive take none). docs/laws.md.
/// Throws std::invalid_argument for an unknown name or a bad config, and
/// PluginError for a plugin that cannot be loaded.
std::unique_ptr<ControlLaw> make_law(const std::string& name, const config::Params& params,
                                     const std::string& law_config);

/// make_law(spec, params) with a law spec "NAME" or "NAME@CONFIG.toml": the
/// form the processes pass on (`--law NAME --law-config FILE` becomes
/// "NAME@FILE"), so `qcar simulate`, qcar-controller and replay build the
/// law through this one call.
std::unique_ptr<ControlLaw> make_law(const std::string& spec, const config::Params& params);

/// The spec "NAME@CONFIG" of a name and a config path ("" : the name alone).
std::string law_spec(const std::string& name, const std::string& law_config);

/// Splits a spec into {name, config} (the config "" when there is none).
std::pair<std::string, std::string> split_law_spec(const std::string& spec);

/// Empty if `name` is a law name make_law accepts (pa, passive, lqr,
/// skyhook, groundhook, plugin:PATH), else the message saying why not.
std::string law_name_error(const std::string& name);

}  // namespace qcar::controller
