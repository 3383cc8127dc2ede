// Skyhook and groundhook on the measured velocities (docs/laws.md), the
// equations shared by qcar's built-in laws and the example plugin, so that
// both compute the same command bit for bit.
//
// The actuator replaces the passive unit on the active rig: it must give the
// static spring too. The desired force on the body (eq. 30: Xb'' gets
// cos(a)/Mb Fhyd; eq. 31: Xw'' gets -cos(a)/Mw Fhyd) is
//   F* cos(a) = -c_sky Xb'                 skyhook damper, body to the sky
//               +c_gnd Xw'                 groundhook damper, wheel to the ground
//               -k_s (Xb - Xw)             the spring the actuator replaces
// and the servovalve tracks it with a proportional force loop,
//   ea = g_f (F* - Fhyd),  g_f = 2 pi f_f / B3,
// which puts the force loop's pole of eq. 32 at -(2 pi f_f + 2 be/(V Ria)):
// f_f is its bandwidth [Hz], B3 = B[2] of eq. 35. ea limited to +-limit.
#pragma once

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "qcar/sdk/law.hpp"

namespace qcar::sdk {

struct HookGains {
  double c_sky = 0;  ///< [N s/m]
  double c_gnd = 0;  ///< [N s/m]
  double k_s = 0;    ///< [N/m]
  double g_f = 0;    ///< [V/N]
  double inv_cos = 1;
  double limit = 0;  ///< [V]
};

/// Defaults: k_s = the passive spring ks; c_sky = 2 zeta sqrt(ks Mb), c_gnd =
/// 2 zeta sqrt(kt Mw) with zeta = zeta_sky / zeta_gnd; f_f = 15 Hz. Config keys:
/// c_sky, c_gnd, k_s, zeta_sky, zeta_gnd, force_bandwidth_hz.
inline HookGains hook_gains(const qcar_law_init& init, const Config& cfg, bool sky, bool gnd) {
  HookGains g;
  g.k_s = cfg.get("k_s", init.spring_stiffness);
  const double zs = cfg.get("zeta_sky", 0.7), zg = cfg.get("zeta_gnd", 0.3);
  g.c_sky = sky ? cfg.get("c_sky", 2.0 * zs * std::sqrt(g.k_s * init.body_mass)) : 0.0;
  g.c_gnd = gnd ? cfg.get("c_gnd", 2.0 * zg * std::sqrt(init.tyre_stiffness * init.wheel_mass)) : 0.0;
  const double ff = cfg.get("force_bandwidth_hz", 15.0);
  if (!(init.B[2] != 0) || !std::isfinite(init.B[2])) throw std::invalid_argument("hook law: B3 of eq. 35 must be non-zero");
  if (!(ff > 0) || !std::isfinite(ff)) throw std::invalid_argument("hook law: force_bandwidth_hz must be > 0");
  for (double v : {g.c_sky, g.c_gnd, g.k_s})
    if (!(v >= 0) || !std::isfinite(v)) throw std::invalid_argument("hook law: c_sky, c_gnd and k_s must be finite and >= 0");
  g.g_f = 2.0 * std::numbers::pi * ff / init.B[2];
  g.inv_cos = 1.0 / init.cos_alpha;
  g.limit = init.voltage_limit;
  return g;
}

inline double hook_command(const HookGains& g, const qcar_measurement& m) {
  const double f = (-g.c_sky * m.vb + g.c_gnd * m.vw - g.k_s * (m.xb - m.xw)) * g.inv_cos;
  return clamp(g.g_f * (f - m.fhyd), g.limit);
}

}  // namespace qcar::sdk
