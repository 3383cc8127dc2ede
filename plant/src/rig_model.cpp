// The rig's right-hand side (eqs. 7-8, 15-25, friction eqs. 9-10), written
// once as a template: double for the integrator, Dual<n> for the Jacobian.

#include "qcar/plant/rig_model.h"

#include <array>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "dual.h"
#include "qcar/plant/friction.h"

namespace qcar::plant {
namespace {

double deg2rad(double deg) { return deg * std::numbers::pi / 180.0; }

}  // namespace

template <class T>
struct RigModel::Aux {
  T fhyd{0.0}, fsusp{0.0}, ffric{0.0}, f_applied{0.0}, aw{0.0}, vw{0.0};
  double ua = 0;
  double net_up = 0, net_down = 0;  // Mb Xb'' if slipping up / down from here
};

RigModel::RigModel(const config::Params& p, Mode mode) : p_(p), mode_(mode) {
  const auto& ps = p.passive;
  const auto& ac = p.actuator;
  const auto& sv = p.servovalve;
  const auto& e = p.effects;
  Mb_ = ps.body_mass;
  Mw_ = ps.wheel_mass + (p.model.add_tyre_mass ? ps.tyre_mass : 0.0);  // convention 3
  // Convention 4 option: the passive units act through the construction angle.
  const double c = p.model.passive_unit_angle_applied
                       ? std::pow(std::cos(deg2rad(ps.passive_unit_angle)), 2)
                       : 1.0;
  ks_ = c * ps.spring_stiffness;
  ks3_ = c * e.spring_cubic;
  bd_ = c * ps.damper_coefficient;
  bd_comp_ = c * e.damper_compression_coefficient;  // 0 = same as bd
  bd_reb_ = c * e.damper_rebound_coefficient;       // 0 = same as bd
  x0_ = e.spool_overlap;
  kt_ = ps.tyre_stiffness;
  bt_ = ps.tyre_damping;
  F_lift_ = (ps.body_mass + Mw_) * p.model.gravity;  // static tyre load
  tan_theta_ = std::tan(deg2rad(ps.passive_unit_angle));
  a0_ = deg2rad(ac.angle);
  cos_a0_ = std::cos(a0_);
  sin_a0_ = std::sin(a0_);
  tan_a0_ = std::tan(a0_);
  L_ = p.model.linkage_length;
  Ac_ = ac.area;
  V_ = ac.chamber_volume;
  be_ = ac.bulk_modulus;
  Ria_ = ac.leakage_resistance;
  Psa_ = ac.supply_pressure;
  Kfa_ = sv.flow_constant;
  ka_ = sv.spool_gain;
  tau_ = sv.time_constant;
  GP_ = sv.da_gain * sv.forward_gain;
  ulim_ = sv.voltage_limit;
  db_ = e.valve_deadband;
  Bva_ = ac.viscous_damping;
  Fac_ = e.actuator_coulomb;
  vac_ = e.actuator_coulomb_velocity;
  // Jacobian-only floor of the orifice sqrt slope (1 ppm of supply).
  sqrt_floor_ = 1e-6 * Psa_;
}

bool RigModel::has_friction() const { return friction::active(p_.friction); }

bool RigModel::is_linear() const {
  const auto& e = p_.effects;
  return mode_ == Mode::Passive && !has_friction() && ks3_ == 0.0 &&
         (bd_comp_ == 0.0 || bd_comp_ == bd_) && (bd_reb_ == 0.0 || bd_reb_ == bd_) && !e.tyre_liftoff &&
         !e.tyre_unilateral;
}

double Spool::value(double t) const { return xs_inf + (xs0 - xs_inf) * std::exp(-(t - t0) / tau); }

namespace {
/// Valve voltage seen by the spool: G P ea (eq. 32) limited; valve_deadband effect.
double valve_voltage(double ea, double GP, double ulim, double db, double* limited) {
  double u = std::clamp(GP * ea, -ulim, ulim);
  if (limited) *limited = u;
  if (db > 0.0) u = (u > 0 ? 1.0 : (u < 0 ? -1.0 : 0.0)) * std::max(std::abs(u) - db, 0.0);
  return u;
}
}  // namespace

double RigModel::spool_target(double ua) const {
  return ka_ * valve_voltage(ua, GP_, ulim_, db_, nullptr);
}

std::vector<double> RigModel::equilibrium(double xr0) const {
  std::vector<double> y(size(), 0.0);
  const int b = body_index();
  // At rest every deviation is zero relative to the road: Xb = Xw = Xr.
  y[b + 0] = xr0;
  y[b + 1] = 0.0;
  y[b + 2] = xr0;
  y[b + 3] = -bt_ * xr0;  // pw = Mw Xw' - bt Xr with Xw' = 0
  if (mode_ == Mode::Active) {
    y[0] = 0.0;             // spool at null
    y[1] = 0.5 * Psa_;      // convention 5: P1 = P2 = Psa/2
    y[2] = 0.5 * Psa_;
  }
  return y;
}

std::vector<double> RigModel::abs_tolerances() const {
  const double ax = p_.simulation.atol_position;
  // A velocity error integrated over the period of the fastest mechanical
  // mode (wheel hop, sqrt(kt/Mw)) is ax of displacement.
  const double w_hop = std::sqrt(kt_ / Mw_);
  const double av = ax * w_hop;
  std::vector<double> a(size());
  const int b = body_index();
  a[b + 0] = ax;
  a[b + 1] = av;
  a[b + 2] = ax;
  a[b + 3] = Mw_ * av;  // momentum
  if (mode_ == Mode::Active) {
    // A pressure error that the hydraulic stiffness 2 be Ac^2 / V turns into
    // ax of actuator displacement.
    const double ap = ax * 2.0 * be_ * Ac_ / V_;
    // A spool error lasts about tau_a (eq. 15); its orifice flow
    // Kfa sqrt(Psa/2) xs moves the piston by ax over that time.
    const double as = ax * Ac_ / (Kfa_ * std::sqrt(0.5 * Psa_) * tau_);
    a[0] = as;
    a[1] = ap;
    a[2] = ap;
  }
  return a;
}

template <class T>
void RigModel::eval(double t, const T* y, const RigInputs& in, const Phase& ph, T* ydot,
                    Aux<T>* aux) const {
  using detail::signed_sqrt;
  using detail::value;
  using std::sqrt;
  using std::tanh;
  const double xr = in.xr.value(t);
  const double vr = in.xr.slope(t);
  const int b = body_index();
  const T& Xb = y[b + 0];
  const T& vb = y[b + 1];
  const T& Xw = y[b + 2];
  const T& pw = y[b + 3];
  // Convention 8: Xw' from the momentum pw = Mw Xw' - bt Xr.
  const T vw = (pw + bt_ * xr) / Mw_;

  T fsusp, f_unit, tan_angle;
  if (mode_ == Mode::Passive) {
    const T d = Xw - Xb;
    const T dv = vw - vb;
    // damper_compression_coefficient effect: bd on the compression stroke.
    double bd = (bd_comp_ > 0.0 && value(dv) > 0.0) ? bd_comp_ : bd_;
    if (bd_reb_ > 0.0 && value(dv) < 0.0) bd = bd_reb_;  // damper_rebound_coefficient effect
    f_unit = ks_ * d + ks3_ * d * d * d;  // spring (+ spring_cubic effect)
    fsusp = f_unit + bd * dv;             // eq. 7: ks (Xw - Xb) + bd (Xw' - Xb')
    tan_angle = T(tan_theta_);
    aux->fhyd = T(0.0);
  } else {
    const T& P1 = y[1];
    const T& P2 = y[2];
    // Valve voltage: G P ea (eq. 32), limited; valve_deadband effect.
    const double u = valve_voltage(in.ua.value(t), GP_, ulim_, db_, &aux->ua);
    T xs;
    if (in.spool.analytic) {
      xs = T(in.spool.value(t));  // eq. 15 solved exactly under the held command
      ydot[0] = T(0.0);           // y[0] is frozen
    } else {
      xs = y[0];
      ydot[0] = (ka_ * u - xs) / tau_;  // eq. 15
    }
    // spool_overlap effect: the orifices open only beyond x0.
    if (x0_ > 0.0) {
      const double a = std::abs(value(xs));
      xs = a > x0_ ? xs - (value(xs) > 0 ? x0_ : -x0_) : T(0.0);
    }
    // eqs. 16-17, switched on the spool direction; tank pressure 0.
    T Q1, Q2;
    if (value(xs) >= 0.0) {
      Q1 = Kfa_ * xs * signed_sqrt(Psa_ - P1, sqrt_floor_);  // supply -> chamber 1
      Q2 = Kfa_ * xs * signed_sqrt(P2, sqrt_floor_);         // chamber 2 -> tank
    } else {
      Q1 = Kfa_ * xs * signed_sqrt(P1, sqrt_floor_);         // chamber 1 -> tank
      Q2 = Kfa_ * xs * signed_sqrt(Psa_ - P2, sqrt_floor_);  // supply -> chamber 2
    }
    // Actuator inclination a -+ da (eqs. 24-25): a' = atan2(L sin a,
    // L cos a + (Xb - Xw)), its cosine and tangent read off the same
    // triangle (adjacent X, opposite Y), without trigonometric calls.
    T ca;
    if (p_.model.delta_alpha_geometry) {
      const T X = L_ * cos_a0_ + (Xb - Xw);
      const double Y = L_ * sin_a0_;
      ca = X / sqrt(X * X + Y * Y);
      tan_angle = Y / X;
    } else {
      ca = T(cos_a0_);
      tan_angle = T(tan_a0_);
    }
    const T rel = vb - vw;
    const T vol_rate = (p_.model.cos_on_volume_rate ? ca : T(1.0)) * Ac_ * rel;  // convention 2
    const T leak = (P1 - P2) / Ria_;
    ydot[1] = (be_ / V_) * (Q1 - vol_rate - leak);  // eq. 21
    ydot[2] = (be_ / V_) * (vol_rate + leak - Q2);  // eq. 22
    const T fhyd = Ac_ * (P1 - P2);                 // eq. 23
    f_unit = fhyd * ca;
    // eq. 24 (convention 1: cos on Fhyd only unless cos_on_viscous).
    fsusp = f_unit - (p_.model.cos_on_viscous ? ca : T(1.0)) * Bva_ * rel;
    if (Fac_ > 0.0) fsusp = fsusp - Fac_ * tanh(rel / vac_);  // actuator_coulomb effect
    aux->fhyd = fhyd;
  }

  // Tyre spring (eq. 8 / 25); tyre_liftoff effect: it cannot pull the wheel down.
  T ft = kt_ * (xr - Xw);
  if (p_.effects.tyre_liftoff && value(ft) < -F_lift_) ft = T(-F_lift_);
  // eqs. 8 / 25 in momentum form: pw' = -Fsusp + kt (Xr - Xw) - bt Xw'.
  T pw_dot = -fsusp + ft - bt_ * vw;
  // tyre_unilateral effect: the contact force F_lift + kt (Xr - Xw) + bt (Xr' - Xw')
  // never pulls; off the road the tyre exerts nothing (Mw Xw'' = -Fsusp - F_lift).
  if (p_.effects.tyre_unilateral && value(ft) + bt_ * (vr - value(vw)) < -F_lift_) pw_dot = -fsusp - F_lift_ - bt_ * vr;
  const T aw = (pw_dot + bt_ * vr) / Mw_;  // Xw'' (friction on the body does not enter)

  const auto& fr = p_.friction;
  const T f_applied = friction::applied_force(fr, f_unit, vb, vw);  // eq. 9 top line
  T ffric(0.0);
  if (!friction::active(fr)) {
    ydot[b + 0] = vb;
    ydot[b + 1] = fsusp / Mb_;  // eq. 7 / 24 without friction
  } else if (ph.stuck) {
    ffric = f_applied;          // the bearing holds the body: Xb' = 0
    ydot[b + 0] = T(0.0);
    ydot[b + 1] = T(0.0);
  } else {
    ffric = friction::slipping(fr, ph.direction, vb, Mw_, aw, tan_angle);  // eqs. 9-10
    ydot[b + 0] = vb;
    ydot[b + 1] = (fsusp - ffric) / Mb_;  // eq. 7 / 24
  }
  ydot[b + 2] = vw;
  ydot[b + 3] = pw_dot;

  aux->fsusp = fsusp;
  aux->ffric = ffric;
  aux->f_applied = f_applied;
  if (friction::active(fr)) {
    aux->net_up = value(fsusp - friction::slipping(fr, 1, vb, Mw_, aw, tan_angle));
    aux->net_down = value(fsusp - friction::slipping(fr, -1, vb, Mw_, aw, tan_angle));
  }
  aux->aw = aw;
  aux->vw = vw;
}

void RigModel::rhs(double t, const double* y, const RigInputs& in, const Phase& ph,
                   double* ydot) const {
  Aux<double> aux;
  eval(t, y, in, ph, ydot, &aux);
}

namespace {
template <int N, class F>
void dual_jacobian(const double* y, double* J, F&& f) {
  std::array<detail::Dual<N>, N> yd, fd;
  for (int i = 0; i < N; ++i) yd[i] = detail::Dual<N>::variable(y[i], i);
  f(yd.data(), fd.data());
  for (int r = 0; r < N; ++r)
    for (int c = 0; c < N; ++c) J[c * N + r] = fd[r].d[c];
}
}  // namespace

void RigModel::jacobian(double t, const double* y, const RigInputs& in, const Phase& ph,
                        double* J) const {
  if (mode_ == Mode::Active) {
    dual_jacobian<7>(y, J, [&](const detail::Dual<7>* yd, detail::Dual<7>* fd) {
      Aux<detail::Dual<7>> aux;
      eval(t, yd, in, ph, fd, &aux);
    });
  } else {
    dual_jacobian<4>(y, J, [&](const detail::Dual<4>* yd, detail::Dual<4>* fd) {
      Aux<detail::Dual<4>> aux;
      eval(t, yd, in, ph, fd, &aux);
    });
  }
}

RigOutputs RigModel::outputs(double t, const double* y, const RigInputs& in, const Phase& ph) const {
  Aux<double> aux;
  std::array<double, 7> ydot{};  // size() <= 7; on the stack: the control period allocates nothing
  eval(t, y, in, ph, ydot.data(), &aux);
  RigOutputs o;
  o.fhyd = aux.fhyd;
  o.fsusp = aux.fsusp;
  o.ffric = aux.ffric;
  o.f_applied = aux.f_applied;
  o.net_up = aux.net_up;
  o.net_down = aux.net_down;
  o.ab = ydot[body_index() + 1];
  o.aw = aux.aw;
  o.vw = aux.vw;
  o.ua = aux.ua;
  return o;
}

void RigModel::roots(double t, const double* y, const RigInputs& in, const Phase& ph, double* g) const {
  Aux<double> aux;
  double ydot[7];
  eval(t, y, in, ph, ydot, &aux);
  if (ph.stuck) {
    // Breakaway needs |F_applied| above the breakaway force AND a direction
    // in which slipping is consistent (the body accelerates that way against
    // the slipping friction; eq. 9's Coulomb term can forbid both).
    // The push must exceed twice [simulation] stick_force_resolution, while
    // a slip continues through Xb' = 0 above once it (Rig's event
    // handling): with this hysteresis no breakaway turns into a slip that
    // ends at once.
    const double consistent =
        std::max(aux.net_up, -aux.net_down) - 2.0 * p_.simulation.stick_force_resolution;
    g[0] = std::min(std::abs(aux.f_applied) - p_.friction.breakaway_force, consistent);
    g[1] = 1.0;
    return;
  }
  g[0] = ph.direction * y[body_index() + 1];
  g[1] = ph.direction * ydot[body_index() + 1];
}

}  // namespace qcar::plant
