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

/// "pa" (gains designed per params.pole_assignment.design_set, convention 12)
/// or "passive". Throws std::invalid_argument for an unknown name.
std::unique_ptr<ControlLaw> make_law(const std::string& name, const config::Params& params);

}  // namespace qcar::controller
