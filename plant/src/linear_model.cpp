// Linearised rig models: eq. 35 (active) and eqs. 7-8 (passive).
//
// Built from the same config::Params as the nonlinear rig, with the same
// model options (docs/model-conventions.md); with the defaults they are
// exactly the matrices printed in the paper.

#include "qcar/plant/linear_model.h"

#include <cmath>
#include <numbers>

namespace qcar::plant {
namespace {

double deg2rad(double deg) { return deg * std::numbers::pi / 180.0; }

/// Mw, with Mr added when the convention-3 option asks for it.
double wheel_mass(const config::Params& p) {
  return p.passive.wheel_mass + (p.model.add_tyre_mass ? p.passive.tyre_mass : 0.0);
}

}  // namespace

ActiveLinearModel active_linear_model(const config::Params& p) {
  const double Mb = p.passive.body_mass;
  const double Mw = wheel_mass(p);
  const double kt = p.passive.tyre_stiffness;
  const double bt = p.passive.tyre_damping;
  const double Bva = p.actuator.viscous_damping;
  const double Ac = p.actuator.area;
  const double V = p.actuator.chamber_volume;
  const double be = p.actuator.bulk_modulus;
  const double Ria = p.actuator.leakage_resistance;
  const double Psa = p.actuator.supply_pressure;
  const double ca = std::cos(deg2rad(p.actuator.angle));  // delta-alpha = 0 (eq. 35)
  // Convention 1 option: eq. 24 as printed also projects the Bva term.
  const double cv = p.model.cos_on_viscous ? ca : 1.0;
  // Convention 2 option: volume rate Ac cos(a) (Xb' - Xw').
  const double cq = p.model.cos_on_volume_rate ? ca : 1.0;

  ActiveLinearModel m;
  m.A.setZero();
  // eq. 30: Xb'' = -Bva/Mb Xb' + Bva/Mb Xw' + cos(a)/Mb Fhyd
  m.A(0, 0) = -cv * Bva / Mb;
  m.A(0, 1) = cv * Bva / Mb;
  m.A(0, 2) = ca / Mb;
  // eq. 31: Xw'' = Bva/Mw Xb' - (Bva + bt)/Mw Xw' - cos(a)/Mw Fhyd - kt/Mw (Xw - Xr) + bt/Mw Xr'
  m.A(1, 0) = Bva / Mw;
  m.A(1, 1) = -(Bva + bt) / Mw;
  m.A(1, 2) = -ca / Mw;
  m.A(1, 4) = -kt / Mw;
  // eq. 32: Fhyd' = -2 be Ac^2/V Xb' + 2 be Ac^2/V Xw' - 2 be/(V Ria) Fhyd + B ea
  m.A(2, 0) = -2.0 * be * Ac * Ac * cq / V;
  m.A(2, 1) = 2.0 * be * Ac * Ac * cq / V;
  m.A(2, 2) = -2.0 * be / (V * Ria);
  // eq. 33: (Xb - Xw)' = Xb' - Xw'
  m.A(3, 0) = 1.0;
  m.A(3, 1) = -1.0;
  // eq. 34: (Xw - Xr)' = Xw' - Xr'
  m.A(4, 1) = 1.0;

  m.B.setZero();
  if (p.paper_design_applied) {
    // [paper_design]: the input gain that reproduces the appendix.
    m.B(2) = p.paper_design.input_gain;
  } else {
    // eq. 27: ksa = Kfa sqrt(Psa/2) per unit spool travel; with eq. 15 in
    // steady state xs = ka ua, so the flow gain per volt is ka Kfa sqrt(Psa/2).
    const double ksa = p.servovalve.spool_gain * p.servovalve.flow_constant * std::sqrt(Psa / 2.0);
    // eq. 32: B[3] = 2 ksa Ac G P be / V
    m.B(2) = 2.0 * ksa * Ac * p.servovalve.da_gain * p.servovalve.forward_gain * be / V;
  }

  m.Gd.setZero();
  m.Gd(1) = bt / Mw;  // eq. 31
  m.Gd(4) = -1.0;     // eq. 34
  return m;
}

PassiveLinearModel passive_linear_model(const config::Params& p) {
  const double Mb = p.passive.body_mass;
  const double Mw = wheel_mass(p);
  // Convention 4 option: ks, bd projected through the passive unit angle.
  const double c = p.model.passive_unit_angle_applied
                       ? std::pow(std::cos(deg2rad(p.passive.passive_unit_angle)), 2)
                       : 1.0;
  const double ks = c * p.passive.spring_stiffness;
  const double bd = c * p.passive.damper_coefficient;
  const double kt = p.passive.tyre_stiffness;
  const double bt = p.passive.tyre_damping;

  PassiveLinearModel m;
  m.A.setZero();
  m.B.setZero();
  // x = [Xb, Xb', Xw, Xw']
  m.A(0, 1) = 1.0;
  // eq. 7: Mb Xb'' = ks (Xw - Xb) + bd (Xw' - Xb')
  m.A(1, 0) = -ks / Mb;
  m.A(1, 1) = -bd / Mb;
  m.A(1, 2) = ks / Mb;
  m.A(1, 3) = bd / Mb;
  m.A(2, 3) = 1.0;
  // eq. 8: Mw Xw'' = -[ks (Xw - Xb) + bd (Xw' - Xb')] + kt (Xr - Xw) + bt (Xr' - Xw')
  m.A(3, 0) = ks / Mw;
  m.A(3, 1) = bd / Mw;
  m.A(3, 2) = -(ks + kt) / Mw;
  m.A(3, 3) = -(bd + bt) / Mw;
  m.B(3, 0) = kt / Mw;
  m.B(3, 1) = bt / Mw;
  return m;
}

}  // namespace qcar::plant
