#pragma once
// Skyhook and groundhook on the measured velocities, built in (docs/laws.md;
// the equations are in qcar/sdk/hook.hpp, shared with the example plugin):
//   F* cos(a) = -c_sky Xb' + c_gnd Xw' - k_s (Xb - Xw),  ea = g_f (F* - Fhyd)
// skyhook: c_gnd = 0; groundhook: c_sky = 0.
#include "qcar/controller/law.h"
#include "qcar/controller/law_setup.h"
#include "qcar/sdk/hook.hpp"

namespace qcar::controller {

class HookLaw final : public ControlLaw {
 public:
  enum class Kind { Skyhook, Groundhook };
  /// Config keys: k_s, force_bandwidth_hz and c_sky, zeta_sky (skyhook) or
  /// c_gnd, zeta_gnd (groundhook). Throws std::invalid_argument naming a bad key.
  HookLaw(Kind kind, const LawSetup& setup);
  Command update(const Measurement& m) override;
  std::string name() const override { return kind_ == Kind::Skyhook ? "skyhook" : "groundhook"; }
  const sdk::HookGains& gains() const { return g_; }

 private:
  Kind kind_;
  sdk::HookGains g_;
};

/// The SDK's view of a measurement.
inline qcar_measurement to_sdk(const Measurement& m) {
  return {m.seq, m.t, m.vb, m.vw, m.fhyd, m.xb, m.xw, m.xr};
}

}  // namespace qcar::controller
