// Built-in skyhook and groundhook laws (see hook_laws.h, qcar/sdk/hook.hpp).
#include "qcar/controller/hook_laws.h"

namespace qcar::controller {

HookLaw::HookLaw(Kind kind, const LawSetup& setup) : kind_(kind) {
  const sdk::Config cfg(setup.init());
  if (kind == Kind::Skyhook) cfg.check_known({"c_sky", "zeta_sky", "k_s", "force_bandwidth_hz"});
  else cfg.check_known({"c_gnd", "zeta_gnd", "k_s", "force_bandwidth_hz"});
  g_ = sdk::hook_gains(setup.init(), cfg, kind == Kind::Skyhook, kind == Kind::Groundhook);
}

Command HookLaw::update(const Measurement& m) {
  const qcar_measurement s = to_sdk(m);
  return {m.seq, m.t, sdk::hook_command(g_, s)};
}

}  // namespace qcar::controller
