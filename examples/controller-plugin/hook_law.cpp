// Example control-law plugin: hybrid skyhook/groundhook on the measured
// velocities (docs/laws.md), built against qcar's installed SDK only.
//
//   F* cos(a) = -c_sky Xb' + c_gnd Xw' - k_s (Xb - Xw),  ea = g_f (F* - Fhyd)
//
// Config (--law-config FILE.toml), every key optional: c_sky, c_gnd [N s/m],
// k_s [N/m], zeta_sky, zeta_gnd (the damping ratios giving the default
// c_sky, c_gnd), force_bandwidth_hz; c_gnd = 0 is the skyhook law, c_sky = 0
// the groundhook law, bit for bit equal to qcar's built-in ones.
//
//   qcar simulate --controller plugin:/path/to/qcar_law_hook.so --law-config hook.toml
//   qcar-controller --law plugin:/path/to/qcar_law_hook.so --law-config hook.toml
#include <qcar/sdk/hook.hpp>
#include <qcar/sdk/law.hpp>

namespace {

class HybridHookLaw final : public qcar::sdk::Law {
 public:
  HybridHookLaw(const qcar_law_init& init, const qcar::sdk::Config& cfg)
      : g_((cfg.check_known({"c_sky", "c_gnd", "k_s", "zeta_sky", "zeta_gnd", "force_bandwidth_hz"}),
            qcar::sdk::hook_gains(init, cfg, true, true))) {}

  double update(const qcar_measurement& m) override { return qcar::sdk::hook_command(g_, m); }

 private:
  qcar::sdk::HookGains g_;
};

}  // namespace

QCAR_LAW_PLUGIN("hook", HybridHookLaw)
