#pragma once
// The 1/4-car test rig, passive and active, integrated with SUNDIALS (ARKODE
// ERKStep by default, CVODE BDF or Adams as options).
//
// Paper: Al-Zughaibi et al., "Design and Investigation of PA Controller for
// Driving Nonlinear Electro Hydraulic Actuator with New Active Suspension
// System Model" (docs/paper reference in docs/architecture.md). Readings of
// ambiguous equations: docs/model-conventions.md.
//
// States are deviations from static equilibrium, up-positive. The wheel uses
// the momentum form  pw = Mw Xw' - bt Xr  (convention 8) so the road enters
// through Xr only and Xr' is never needed:
//   pw' = -Fsusp + kt (Xr - Xw) - bt Xw'          (eq. 8 / eq. 25)
//
// Passive rig (eqs. 7-8):
//   Mb Xb'' = ks (Xw - Xb) + bd (Xw' - Xb') - Ffric            (eq. 7)
//   Mw Xw'' = -[ks (Xw - Xb) + bd (Xw' - Xb')] + kt (Xr - Xw) + bt (Xr' - Xw')  (eq. 8)
//
// Active rig (eqs. 15-25), chamber pressures absolute, null P1 = P2 = Psa/2:
//   xs' = (ka ua - xs) / tau_a                                  (eq. 15)
//   xs >= 0: Q1 = Kfa xs sqrt(Psa - P1), Q2 = Kfa xs sqrt(P2)   (eqs. 16-17)
//   xs <  0: Q1 = Kfa xs sqrt(P1),       Q2 = Kfa xs sqrt(Psa - P2)
//   (V/beta) P1' = Q1 - Ac (Xb' - Xw') - (P1 - P2)/Ria          (eq. 21)
//   (V/beta) P2' = Ac (Xb' - Xw') + (P1 - P2)/Ria - Q2          (eq. 22)
//   Fhyd = Ac (P1 - P2)                                         (eq. 23)
//   Mb Xb'' = Fhyd cos(a) - Bva (Xb' - Xw') - Ffric             (eq. 24, convention 1)
//   Mw Xw'' = -[Fhyd cos(a) - Bva (Xb' - Xw')] + kt (Xr - Xw) + bt (Xr' - Xw')  (eq. 25)
//
// Body-bearing friction Ffric (eqs. 9-10, Stribeck): see friction.h; the
// equations with every option and [effects] term: rig_model.h.
//
// Integration ([simulation] method, plant/src/integrator.h): ARKODE's
// explicit Runge-Kutta (Cash-Karp 6(4,5), the default), or CVODE BDF or
// Adams, Newton with a dense direct solver and the exact Jacobian
// (forward-mode differentiation of the one right-hand side). Each advance()
// stops exactly at its end time (the integrator's stop time). Under a held command (zero-order
// hold: Hermite::hold) the spool follows eq. 15's exact solution (Spool in
// rig_model.h), so a command that jumps between periods needs no restart;
// a smooth command is integrated with eq. 15, and restarts the integrator
// only where it is not C1. Stick/slip transitions are located by root
// finding (g = s Xb' slipping, |F_applied| - breakaway stuck; a second root
// s Xb'' splits a slip at its speed minimum) and restart the integrator in
// the new phase. A linear rig (RigModel::is_linear: the
// passive rig without friction or nonlinear effects) is advanced by its
// exact discrete-time solution instead ([simulation] exact_linear).
// Same calls, bit-identical results.

#include <cstdint>
#include <memory>
#include <string>

#include "qcar/config/params.h"
#include "qcar/plant/input.h"

namespace qcar::plant {

enum class Mode { Passive, Active };

std::string to_string(Mode m);
Mode mode_from_string(const std::string& s);  // "passive" | "active", throws std::invalid_argument

/// Ground truth of the rig (for logging; controllers never read it).
struct State {
  double t = 0;
  double xb = 0, vb = 0;   ///< body displacement [m], velocity [m/s]
  double xw = 0, vw = 0;   ///< wheel displacement [m], velocity [m/s]
  double xr = 0;           ///< road (rig base) displacement [m]
  double xs = 0;           ///< servovalve spool position [m] (active)
  double p1 = 0, p2 = 0;   ///< chamber pressures [Pa] absolute (active)
  double fhyd = 0;         ///< actuator force Ac (P1 - P2) [N] (active)
  double fsusp = 0;        ///< force of the suspension (passive units or actuator) on the body [N]
  double ffric = 0;        ///< body-bearing friction force [N]
  double ab = 0, aw = 0;   ///< accelerations [m/s^2]
  double ua = 0;           ///< servovalve command applied [V] (after limit)
  bool stuck = false;      ///< body bearings in the stick phase
};

/// What the rig's transducers report: what a controller or a measured file
/// sees. Sensor effects (gain, delay) of config::Effects apply here.
struct Sensors {
  std::uint64_t seq = 0;          ///< sample index k (the control period; set by the loop)
  double t = 0;
  double xr = 0, xb = 0, xw = 0;  ///< displacements [m]
  double vb = 0, vw = 0;          ///< velocities [m/s]
  double fhyd = 0;                ///< actuator force [N]
  double p1 = 0, p2 = 0;          ///< chamber pressures [Pa]
  double ab = 0;                  ///< body acceleration [m/s^2]
  double xs = 0;                  ///< spool position [m]
};

/// Counters of the integrator, for benchmarks and reports.
struct IntegratorStats {
  long steps = 0;
  long rhs_evals = 0;
  long jac_evals = 0;
  long root_events = 0;  ///< stick/slip transitions located by root finding
  long error_test_failures = 0;   ///< local error test failures
  long nonlinear_iterations = 0;  ///< Newton iterations
  long restarts = 0;     ///< integrator restarts after reset (events, command jumps)
};

class Rig {
 public:
  Rig(const config::Params& params, Mode mode);
  ~Rig();
  Rig(Rig&&) noexcept;
  Rig& operator=(Rig&&) noexcept;

  /// At rest in static equilibrium at time t0, road at xr0.
  void reset(double t0 = 0.0, double xr0 = 0.0);

  /// Advances from the current time to xr.t1 (== ua.t1), with the road
  /// displacement xr(t) and the servovalve command ua(t) given over the
  /// interval. ua is ignored by the passive rig. ua is the command ea of
  /// eq. 36 [V]: the valve sees G P ea limited to +-voltage_limit (State::ua).
  /// Throws std::runtime_error naming the SUNDIALS flag if integration fails,
  /// std::invalid_argument if t1 is not after the current time.
  void advance(const Hermite& xr, const Hermite& ua);
  /// The same with the command held at `ua` over the interval (zero-order
  /// hold, convention 9: a controller's command): eq. 15's spool is solved
  /// exactly, so the jump at t0 needs no integrator restart.
  void advance(const Hermite& xr, double ua);

  const State& state() const;
  Sensors sensors() const;
  Mode mode() const;
  const config::Params& params() const;
  IntegratorStats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace qcar::plant
