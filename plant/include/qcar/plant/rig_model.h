#pragma once
// The rig's equations as a first-order system y' = f(t, y), for an
// integrator (qcar::plant::Rig drives it with SUNDIALS) or for analysis.
//
// Passive rig (eqs. 7-8), y = [Xb, Xb', Xw, pw]:
//   Xw'  = (pw + bt Xr) / Mw                      (convention 8: momentum form)
//   Fsusp = c [ks d + ks3 d^3 + bd(dv) dv],  d = Xw - Xb, dv = Xw' - Xb'
//          c = cos^2(theta) only with [model] passive_unit_angle_applied;
//          bd(dv) = damper_compression_coefficient for dv > 0 when set (effect),
//                   damper_rebound_coefficient for dv < 0 when set (effect)
//   Mb Xb'' = Fsusp - Ffric                       (eq. 7)
//   pw'  = -Fsusp + Ft - bt Xw',  Ft = kt (Xr - Xw) (eq. 8)
//          tyre_liftoff effect: Ft >= -(Mb + Mw) g
//          tyre_unilateral effect: the whole contact force is >= 0,
//            Ft + bt (Xr' - Xw') >= -(Mb + Mw) g (spring and damping clipped
//            together; then pw' = -Fsusp - (Mb + Mw) g - bt Xr')
//
// Active rig (eqs. 15-25), y = [xs, P1, P2, Xb, Xb', Xw, pw]:
//   u    = db(clamp(G P ua, +-voltage_limit))     db: valve_deadband effect
//   xs'  = (ka u - xs) / tau_a                    (eq. 15)
//   Q1, Q2 by spool direction                     (eqs. 16-17, signed sqrt, tank 0)
//          spool_overlap effect x0: eqs. 16-17 with the opening
//          sign(xs) max(|xs| - x0, 0) in place of xs (no flow inside the overlap)
//   (V/be) P1' = Q1 - Ac cq (Xb' - Xw') - (P1 - P2)/Ria   (eq. 21)
//   (V/be) P2' = Ac cq (Xb' - Xw') + (P1 - P2)/Ria - Q2   (eq. 22)
//   Fhyd = Ac (P1 - P2)                                    (eq. 23)
//   Fsusp = Fhyd cos(a') - cv Bva (Xb' - Xw') - Fc tanh((Xb' - Xw')/vc)  (eq. 24)
//   Mb Xb'' = Fsusp - Ffric;  pw' = -Fsusp + Ft - bt Xw'   (eqs. 24-25)
//   a' = alpha, or with [model] delta_alpha_geometry
//        a' = atan(L sin a / (L cos a + (Xb - Xw))), L = linkage_length;
//   cq = cos(a') only with cos_on_volume_rate, cv = cos(a') only with cos_on_viscous;
//   Fc, vc: actuator_coulomb effect.
//
// Friction Ffric (friction.h) has two phases (Phase): slipping in a
// direction, and stuck with Xb' held at 0 (then Xb' = Xb'' = 0). The root
// function locates the end of the current phase.

#include <vector>

#include "qcar/config/params.h"
#include "qcar/plant/input.h"
#include "qcar/plant/rig.h"

namespace qcar::plant {

/// The spool position under a held command (zero-order hold): eq. 15 with
/// u constant over the interval has the exact solution
///   xs(t) = xs_inf + (xs0 - xs_inf) exp(-(t - t0) / tau_a),  xs_inf = ka u.
/// With it the spool leaves the integrated state, and a command that jumps
/// at a period boundary puts only a kink into xs (a jump into P1'', P2'')
/// instead of a jump into the right-hand side (which would force a
/// restart of the integrator every period).
struct Spool {
  bool analytic = false;  ///< xs from the formula (y[0] frozen) instead of eq. 15 integrated
  double t0 = 0, xs0 = 0, xs_inf = 0, tau = 1;
  double value(double t) const;
};

/// Inputs over one interval.
struct RigInputs {
  Hermite xr;  ///< road displacement [m]
  Hermite ua;  ///< command ea [V] (the valve sees G P ea, limited)
  Spool spool; ///< active rig under a held command: the exact spool (eq. 15)
};

/// Body-bearing friction phase.
struct Phase {
  bool stuck = false;
  int direction = 1;  ///< slipping direction sign(Xb') while not stuck
};

/// Algebraic quantities at (t, y).
struct RigOutputs {
  double fhyd = 0;       ///< Ac (P1 - P2) [N]
  double fsusp = 0;      ///< suspension (unit or actuator) force on the body [N]
  double ffric = 0;      ///< bearing friction [N]
  double f_applied = 0;  ///< eq. 9 top line: force the stuck bearing must hold [N]
  double ab = 0, aw = 0; ///< accelerations [m/s^2]
  double vw = 0;         ///< wheel velocity [m/s]
  double ua = 0;         ///< valve voltage after the limit [V]
  /// Mb Xb'' the body would have slipping up (+1) / down (-1) from this
  /// state (0 without friction): slipping in s is consistent when s net_s > 0.
  double net_up = 0, net_down = 0;
};

class RigModel {
 public:
  RigModel(const config::Params& p, Mode mode);

  Mode mode() const { return mode_; }
  int size() const { return mode_ == Mode::Active ? 7 : 4; }
  /// Index of Xb in y (Xb', Xw, pw follow).
  int body_index() const { return mode_ == Mode::Active ? 3 : 0; }
  bool has_friction() const;
  /// True when the equations are linear in (y, Xr): the passive rig without
  /// friction and without a nonlinear effect (spring_cubic, damper
  /// asymmetry, tyre lift-off). Then y' = A y + B Xr(t) exactly.
  bool is_linear() const;
  /// Spool target ka u of eq. 15 for a command ea held at `ua` [m]
  /// (u = G P ea limited, with the valve_deadband effect).
  double spool_target(double ua) const;
  /// The spool time constant tau_a [s] (eq. 15).
  double spool_time_constant() const { return tau_; }

  /// Static equilibrium with the road at xr0 (null point P1 = P2 = Psa/2).
  std::vector<double> equilibrium(double xr0) const;
  /// Per-state absolute tolerances, each equivalent to atol_position of displacement.
  std::vector<double> abs_tolerances() const;

  void rhs(double t, const double* y, const RigInputs& in, const Phase& ph, double* ydot) const;
  /// Exact Jacobian df/dy (forward-mode differentiation of rhs), column-major n x n.
  void jacobian(double t, const double* y, const RigInputs& in, const Phase& ph, double* J) const;
  RigOutputs outputs(double t, const double* y, const RigInputs& in, const Phase& ph) const;

  /// The phase's root functions, g[0..kRoots-1]:
  ///  g[0], the transition: s Xb' while slipping (falls through 0 when the
  ///    body stops); while stuck min(|F_applied| - breakaway, max(net_up,
  ///    -net_down)), rising through 0 at breakaway into a consistent slip;
  ///  g[1], a split, no transition: s Xb'' while slipping, rising through 0
  ///    where the slip speed |Xb'| has a minimum. Stopping there keeps s Xb'
  ///    monotone within every step, so a dip of the speed through 0 and back
  ///    inside one long step (a reversal a one-step method would step over)
  ///    is still seen by g[0]. 1 while stuck.
  static constexpr int kRoots = 2;
  void roots(double t, const double* y, const RigInputs& in, const Phase& ph, double* g) const;
  /// Root directions for the phase (g[0]: -1 slipping, +1 stuck; g[1]: +1).
  static void root_directions(const Phase& ph, int* dir) {
    dir[0] = ph.stuck ? 1 : -1;
    dir[1] = 1;
  }


 private:
  template <class T>
  struct Aux;
  template <class T>
  void eval(double t, const T* y, const RigInputs& in, const Phase& ph, T* ydot, Aux<T>* aux) const;

  config::Params p_;
  Mode mode_;
  // Derived constants (all from p_).
  double Mb_, Mw_, ks_, ks3_, bd_, bd_comp_, bd_reb_, kt_, bt_, F_lift_, x0_;
  double tan_theta_;
  double a0_, L_;
  double cos_a0_, sin_a0_, tan_a0_;  ///< of the actuator's static inclination a0
  double Ac_, V_, be_, Ria_, Psa_, Kfa_, ka_, tau_, GP_, ulim_, db_, Bva_, Fac_, vac_;
  double sqrt_floor_;
};

}  // namespace qcar::plant
