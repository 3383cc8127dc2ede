#pragma once
// Body-bearing friction (paper section 4), as pure functions.
//
// The bearings guide the body against the rig frame, so friction acts on the
// absolute body velocity Xb' (convention 10). Two phases:
//
//  * Slipping (Xb' != 0), direction s = sign(Xb') held by the rig between
//    located events, so the force is smooth within a phase:
//      simple  (eq. 10):  F = s Ce exp(|Xb'|/e1) + D Xb'
//      general (eq. 9):   F = s Ce exp(|Xb'|/e1) + mu Mw Xw'' / tan(a -+ da) + D Xb'
//                         (the Coulomb term exactly as printed: Xw'' signed,
//                          a -+ da the actuator angle, or the passive unit
//                          angle on the passive rig)
//      stribeck:          F = s [Fc + (Fs - Fc) exp(-(Xb'/vs)^2)] + D Xb'
//    with e1 < 0 the Stribeck term decays with speed. |Xb'| is taken as
//    s Xb', which equals it in the phase and extends the force smoothly
//    across Xb' = 0 for the root finder.
//  * Stuck (Xb' = 0): eq. 9/10 top line. The applied force
//      F_applied = F_unit - Bv (Xb' - Xw')
//    (F_unit = Fhyd cos(a -+ da) on the active rig; the passive unit's
//    spring force on the passive rig) is held by the bearings, F = F_applied,
//    as long as |F_applied| <= breakaway_force - and beyond it while no
//    slip direction is consistent, i.e. while the slipping friction at
//    Xb' = 0 (Stribeck static force, or eq. 9's Coulomb term) would push
//    the body back against the force on it. The body breaks away into the
//    consistent direction; when it stops while slipping it sticks if the
//    bearing holds, else continues in a consistent direction. (Without
//    this rule eq. 9's Coulomb term could alternate slip directions at
//    Xb' = 0 with zero-length phases.)
//
// The functions are templates so that the rig's automatic-differentiation
// Jacobian sees exactly the same expressions; use them with double.

#include <cmath>

#include "qcar/config/params.h"

namespace qcar::plant::friction {

/// Velocity-dependent part of the slipping friction (Stribeck + viscous),
/// for direction s = +1/-1 (eq. 10; the same terms in eq. 9).
template <class T>
T velocity_term(const config::Friction& f, int s, const T& vb) {
  using std::exp;
  const double sd = static_cast<double>(s);
  switch (f.model) {
    case config::FrictionModel::Simple:
    case config::FrictionModel::General:
      // eqs. 9-10: +-Ce exp(|Xb'|/e1) + D Xb'
      return sd * f.stribeck_level * exp(sd * vb / f.stribeck_velocity) + f.viscous_coefficient * vb;
    case config::FrictionModel::Stribeck: {
      // sign(v) [Fc + (Fs - Fc) exp(-(|v|/vs)^2)] + D v
      const T r = vb / f.stribeck_speed;
      return sd * (f.coulomb_force + (f.static_force - f.coulomb_force) * exp(-(r * r))) +
             f.viscous_coefficient * vb;
    }
    case config::FrictionModel::None:
      break;
  }
  return T(0.0) * vb;
}

/// Eq. 9 Coulomb term mu Mw Xw'' / tan(angle), as printed (general model only).
template <class T, class A>
T coulomb_term(const config::Friction& f, double Mw, const T& aw, const A& tan_angle) {
  if (f.model != config::FrictionModel::General) return T(0.0) * aw;
  return f.coulomb_coefficient * Mw * aw / tan_angle;
}

/// Total slipping friction in direction s: eq. 10 (simple), eq. 9 (general), Stribeck.
template <class T, class A>
T slipping(const config::Friction& f, int s, const T& vb, double Mw, const T& aw, const A& tan_angle) {
  return velocity_term(f, s, vb) + coulomb_term(f, Mw, aw, tan_angle);
}

/// Eq. 9/10 top line: the force the stuck bearing must hold.
template <class T>
T applied_force(const config::Friction& f, const T& unit_force, const T& vb, const T& vw) {
  return unit_force - f.stiction_damping * (vb - vw);
}

/// True when the stuck bearing holds `applied` (|F_applied| <= breakaway).
inline bool holds(const config::Friction& f, double applied) {
  return std::abs(applied) <= f.breakaway_force;
}

/// Whether the model has a friction force (and a stuck phase) at all.
inline bool active(const config::Friction& f) { return f.model != config::FrictionModel::None; }

}  // namespace qcar::plant::friction
