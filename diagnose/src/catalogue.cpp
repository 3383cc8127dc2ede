// The catalogue of candidate effects (see catalogue.h).
#include "qcar/diagnose/catalogue.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace qcar::diagnose {

double ParamSpec::value(double z) const { return kind == ParamKind::Log ? x0 * std::exp(z) : x0 + scale * z; }

bool ParamSpec::plausible(double z) const {
  // At a bound of z: the fit wanted to go further than any physical value.
  const double tol = 1e-6 * std::max(1.0, z_hi - z_lo);
  // The lower bound is a finding only when the value may not vanish (a term
  // that may be absent - a viscous or Coulomb coefficient - may go to it).
  if (z <= z_lo + tol && z_lo != 0.0 && plausible_lo > 0) return false;
  if (z >= z_hi - tol && !upper_bound_is_a_limit) return false;
  const double v = value(z);
  return v >= plausible_lo && v <= plausible_hi;
}

namespace {

// Log-spaced multiplicative starts for a one-parameter Log candidate.
std::vector<std::vector<double>> log_starts(std::initializer_list<double> factors) {
  std::vector<std::vector<double>> s;
  for (double f : factors) s.push_back({std::log(f)});
  return s;
}

// A positive parameter fitted as x0 exp(z), z in [ln lo, ln hi]; plausible
// within [plo, phi] x x0 (class 6: the rig was measured, so a value an order
// of magnitude off the set's means the form absorbs something else).
ParamSpec log_param(std::string name, std::string unit, double x0, double lo_factor, double hi_factor,
                    double plo = 0.1, double phi = 10.0) {
  ParamSpec s{std::move(name), std::move(unit), ParamKind::Log, x0, 1.0, std::log(lo_factor), std::log(hi_factor)};
  s.plausible_lo = plo * x0;
  s.plausible_hi = phi * x0;
  return s;
}
ParamSpec linear_param(std::string name, std::string unit, double x0, double scale, double z_lo, double z_hi,
                       double plo, double phi) {
  ParamSpec s{std::move(name), std::move(unit), ParamKind::Linear, x0, scale, z_lo, z_hi};
  s.plausible_lo = plo;
  s.plausible_hi = phi;
  return s;
}
constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

std::vector<std::string> catalogue_names() {
  return {"body_friction", "damper_asymmetry", "spring_nonlinearity", "tyre_stiffness", "tyre_liftoff",
          "body_mass",     "sensor_delay",     "sensor_gain",         "servovalve_lag",  "valve_deadband",
          "actuator_leakage", "bulk_modulus",  "actuator_friction", "spool_overlap"};
}

namespace {

// Candidates of the catalogue: friction.
void add_friction([[maybe_unused]] const config::Params& base, [[maybe_unused]] bool active,
    [[maybe_unused]] const DataScales& sc, std::vector<Candidate>& out) {
  {  // Body-bearing friction, standard Stribeck form with a stuck phase:
     //   F = sign(Xb') [Fc + (Fs - Fc) exp(-(|Xb'|/vs)^2)] + D Xb'   (eqs. 9-10 family)
    const auto& f = base.friction;
    const double fc0 = f.coulomb_force > 0 ? f.coulomb_force : f.stribeck_level;
    const double dfs0 = std::max(f.static_force - fc0, 0.25 * fc0);
    Candidate c;
    c.name = "body_friction";
    c.description = "body-bearing friction (stick, Stribeck, Coulomb, viscous) on Xb'";
    c.params = {log_param("coulomb_force", "N", fc0, 1e-3, 1e2),
                log_param("static_excess", "N", dfs0, 1e-3, 1e2),
                log_param("stribeck_speed", "m/s", f.stribeck_speed, 1e-2, 1e2),
                log_param("viscous_coefficient", "N s/m", std::max(f.viscous_coefficient, 1e-3), 1e-4, 1e2, 0, kInf)};
    c.params[1].plausible_lo = 0;  // no stiction peak at all is physical
    c.params[2].plausible_lo = 0;  // any Stribeck speed the data can resolve
    c.params[2].plausible_hi = kInf;
    c.params[2].upper_bound_is_a_limit = true;  // 100 x the set's: no Stribeck decay the data can see
    c.apply = [](config::Params& p, const std::vector<double>& v) {
      p.friction.model = config::FrictionModel::Stribeck;
      p.friction.coulomb_force = v[0];
      p.friction.static_force = v[0] + v[1];
      p.friction.breakaway_force = v[0] + v[1];
      p.friction.stribeck_level = v[0];
      p.friction.stribeck_speed = v[2];
      p.friction.stribeck_velocity = -v[2];
      p.friction.viscous_coefficient = v[3];
    };
    // A grid over the Coulomb level and the static excess: the stuck phase
    // makes the cost of the breakaway force rugged far from its minimum. It
    // spans a quarter to 1.6 times the set's levels: a light bearing (a
    // quarter of the set's friction) is reached from below, not only from
    // the set's own values.
    for (double f1 : {0.25, 0.6, 1.6})
      for (double f2 : {0.3, 1.0, 3.0}) c.starts.push_back({std::log(f1), std::log(f2), 0.0, 0.0});
    out.push_back(std::move(c));
  }
  {  // Body-bearing friction, the paper's general model (eq. 9) with its stuck phase:
     //   F = s Ce exp(|Xb'|/e1) + mu Mw Xw'' / tan(a) + D Xb',  breakaway Fb
     // (eq. 10 is its mu = 0 case). The same cause as above in the paper's
     // own form: its Coulomb term follows the wheel's acceleration, which
     // no function of Xb' alone can stand in for.
    const auto& f = base.friction;
    Candidate c;
    c.name = "body_friction";
    c.description = "body-bearing friction, the paper's general model (eq. 9: Stribeck exponential, "
                    "Coulomb term mu Mw Xw''/tan(alpha), viscous, stick up to breakaway)";
    c.params = {log_param("stribeck_level", "N", std::max(f.stribeck_level, 1e-3), 1e-3, 1e2),
                log_param("stribeck_speed", "m/s", std::abs(f.stribeck_velocity), 1e-2, 1e2),
                log_param("coulomb_coefficient", "-", std::max(f.coulomb_coefficient, 1e-3), 1e-3, 1e2),
                log_param("viscous_coefficient", "N s/m", std::max(f.viscous_coefficient, 1e-3), 1e-4, 1e2, 0, kInf),
                log_param("breakaway_force", "N", std::max(f.breakaway_force, 1e-3), 1e-3, 1e2)};
    c.params[1].plausible_lo = 0;
    c.params[1].plausible_hi = kInf;
    c.params[1].upper_bound_is_a_limit = true;
    c.params[2].plausible_lo = 0;  // mu = 0 is eq. 10
    c.apply = [](config::Params& p, const std::vector<double>& v) {
      p.friction.model = config::FrictionModel::General;
      p.friction.stribeck_level = v[0];
      p.friction.stribeck_velocity = -v[1];  // e1 < 0: decays with |Xb'|
      p.friction.stribeck_speed = v[1];
      p.friction.coulomb_coefficient = v[2];
      p.friction.viscous_coefficient = v[3];
      p.friction.breakaway_force = v[4];
      p.friction.static_force = v[4];
      p.friction.coulomb_force = v[0];
    };
    // A grid over the level, the Coulomb coefficient and the breakaway force.
    for (double f1 : {0.5, 1.0, 1.6})
      for (double f2 : {0.2, 1.0, 4.0})
        for (double f3 : {0.6, 1.0, 1.5}) c.starts.push_back({std::log(f1), 0.0, std::log(f2), 0.0, std::log(f3)});
    out.push_back(std::move(c));
  }
}

// Candidates of the catalogue: passive.
void add_passive([[maybe_unused]] const config::Params& base, [[maybe_unused]] bool active,
    [[maybe_unused]] const DataScales& sc, std::vector<Candidate>& out) {
  if (!active) {
    // Both sides of the damper (class 3): compression (Xw' - Xb' > 0) and
    // rebound coefficients, each free; one side off nominal leaves the
    // other at its baseline value.
    const double bd = base.passive.damper_coefficient;
    const double bc0 = base.effects.damper_compression_coefficient > 0 ? base.effects.damper_compression_coefficient : bd;
    const double br0 = base.effects.damper_rebound_coefficient > 0 ? base.effects.damper_rebound_coefficient : bd;
    Candidate c;
    c.name = "damper_asymmetry";
    c.description = "damper coefficients in compression (Xw' - Xb' > 0) and rebound differ from the set's";
    c.params = {log_param("damper_compression_coefficient", "N s/m", bc0, 0.05, 20, 0.2, 5),
                log_param("damper_rebound_coefficient", "N s/m", br0, 0.05, 20, 0.2, 5)};
    c.apply = [](config::Params& p, const std::vector<double>& v) {
      p.effects.damper_compression_coefficient = v[0];
      p.effects.damper_rebound_coefficient = v[1];
    };
    for (double a : {0.6, 1.6})
      for (double b : {0.6, 1.6}) c.starts.push_back({std::log(a), std::log(b)});
    out.push_back(std::move(c));
  }
  if (!active && sc.max_travel > 0) {
    // ks3 in units of ks / travel^2: z = 1 doubles the spring force at full travel.
    Candidate c;
    c.name = "spring_nonlinearity";
    c.description = "cubic spring term: F = ks d + ks3 d^3";
    const double u = base.passive.spring_stiffness / (sc.max_travel * sc.max_travel);
    // Plausible: the spring force at full travel between 0.2 and 5 times linear.
    c.params = {linear_param("spring_cubic", "N/m^3", base.effects.spring_cubic, u, -0.9, 20, -0.8 * u, 4 * u)};
    c.apply = [](config::Params& p, const std::vector<double>& v) { p.effects.spring_cubic = v[0]; };
    c.starts = {{-0.3}, {0.1}, {0.3}, {1.0}};
    out.push_back(std::move(c));
  }
  {
    Candidate c;
    c.name = "tyre_stiffness";
    c.description = "tyre stiffness kt differs from the parameter set";
    c.params = {log_param("tyre_stiffness", "N/m", base.passive.tyre_stiffness, 0.05, 20, 0.2, 5)};
    c.apply = [](config::Params& p, const std::vector<double>& v) { p.passive.tyre_stiffness = v[0]; };
    c.starts = log_starts({0.3, 0.6, 1.5, 3.0});
    out.push_back(std::move(c));
  }
}

// Candidates of the catalogue: tyre, body, sensor.
void add_tyre_body_sensor([[maybe_unused]] const config::Params& base, [[maybe_unused]] bool active,
    [[maybe_unused]] const DataScales& sc, std::vector<Candidate>& out) {
  if (!base.effects.tyre_liftoff && !base.effects.tyre_unilateral) {
    // Class 5: off the road the tyre exerts no force at all, and the contact
    // force (spring plus damping) never pulls the wheel down.
    Candidate c;
    c.name = "tyre_liftoff";
    c.description = "unilateral tyre: the contact force (static load + spring + damping) never pulls the wheel down; "
                    "off the road the tyre exerts nothing";
    c.apply = [](config::Params& p, const std::vector<double>&) { p.effects.tyre_unilateral = true; };
    out.push_back(std::move(c));
    // The same cause in the spring-only form (the tyre damping stays on in
    // the air); choosing one retires the other.
    Candidate s;
    s.name = "tyre_liftoff";
    s.description = "the tyre spring cannot pull the wheel down beyond the static load (tyre damping kept)";
    s.apply = [](config::Params& p, const std::vector<double>&) { p.effects.tyre_liftoff = true; };
    out.push_back(std::move(s));
  }
  {
    Candidate c;
    c.name = "body_mass";
    c.description = "body mass Mb differs from the parameter set";
    c.params = {log_param("body_mass", "kg", base.passive.body_mass, 0.2, 5, 0.5, 2)};
    c.apply = [](config::Params& p, const std::vector<double>& v) { p.passive.body_mass = v[0]; };
    c.starts = log_starts({0.8, 0.9, 1.1, 1.25});
    out.push_back(std::move(c));
  }
  {
    // Class 2: a delay per transducer, in samples of the file (scale =
    // sample step); plausible up to 50 ms.
    Candidate c;
    c.name = "sensor_delay";
    c.description = "the body and/or wheel displacement sensor reports late (a delay per channel)";
    c.params = {linear_param("sensor_delay_xb", "s", base.effects.sensor_delay_xb, sc.step, 0.0, 200.0, 0, 0.05),
                linear_param("sensor_delay_xw", "s", base.effects.sensor_delay_xw, sc.step, 0.0, 200.0, 0, 0.05)};
    c.apply = [](config::Params& p, const std::vector<double>& v) {
      p.effects.sensor_delay_xb = std::max(v[0], 0.0);
      p.effects.sensor_delay_xw = std::max(v[1], 0.0);
    };
    c.starts = {{0.5, 0.5}, {2.5, 0.0}, {0.0, 2.5}, {7.0, 0.0}, {0.0, 7.0}, {7.0, 7.0}, {25.0, 25.0}};
    out.push_back(std::move(c));
  }
  {
    Candidate c;
    c.name = "sensor_gain";
    c.description = "the body and wheel displacement sensors are mis-scaled (a gain per channel)";
    c.params = {linear_param("sensor_gain_xb", "-", base.effects.sensor_gain[1], 0.05, -10, 10, 0.5, 1.5),
                linear_param("sensor_gain_xw", "-", base.effects.sensor_gain[2], 0.05, -10, 10, 0.5, 1.5)};
    c.apply = [](config::Params& p, const std::vector<double>& v) {
      p.effects.sensor_gain[1] = v[0];
      p.effects.sensor_gain[2] = v[1];
    };
    c.starts = {{0.3, 0.3}, {-1.3, 0.7}, {1.3, -0.7}};
    out.push_back(std::move(c));
  }
}

// Candidates of the catalogue: active.
void add_active([[maybe_unused]] const config::Params& base, [[maybe_unused]] bool active,
    [[maybe_unused]] const DataScales& sc, std::vector<Candidate>& out) {
  if (active) {
    {
      Candidate c;
      c.name = "servovalve_lag";
      c.description = "servovalve time constant tau_a differs (eq. 15)";
      c.params = {log_param("time_constant", "s", base.servovalve.time_constant, 0.02, 50, 0.1, 10)};
      c.apply = [](config::Params& p, const std::vector<double>& v) { p.servovalve.time_constant = v[0]; };
      c.starts = log_starts({0.3, 0.6, 1.6, 3.5});
      out.push_back(std::move(c));
    }
    if (sc.max_ua > 0) {
      Candidate c;
      c.name = "valve_deadband";
      c.description = "servovalve dead band: |ua| below it moves no spool";
      c.params = {linear_param("valve_deadband", "V", base.effects.valve_deadband, 0.01 * sc.max_ua, 0.0, 60, 0,
                               0.5 * sc.max_ua)};
      c.apply = [](config::Params& p, const std::vector<double>& v) { p.effects.valve_deadband = std::max(v[0], 0.0); };
      c.starts = {{1.0}, {3.0}, {10.0}};
      out.push_back(std::move(c));
    }
    {
      Candidate c;
      c.name = "actuator_leakage";
      c.description = "cross-port leakage resistance Ria differs (eqs. 21-22)";
      c.params = {log_param("leakage_resistance", "Pa s/m^3", base.actuator.leakage_resistance, 1e-3, 1e3, 0, kInf)};
      c.apply = [](config::Params& p, const std::vector<double>& v) { p.actuator.leakage_resistance = v[0]; };
      c.starts = log_starts({0.03, 0.1, 0.3, 3.0});
      out.push_back(std::move(c));
    }
    {
      Candidate c;
      c.name = "bulk_modulus";
      c.description = "effective bulk modulus beta_e differs (eqs. 21-22)";
      c.params = {log_param("bulk_modulus", "Pa", base.actuator.bulk_modulus, 0.02, 50, 0.05, 20)};
      c.apply = [](config::Params& p, const std::vector<double>& v) { p.actuator.bulk_modulus = v[0]; };
      c.starts = log_starts({0.25, 0.6, 1.6, 3.5});
      out.push_back(std::move(c));
    }
    if (sc.max_fhyd > 0) {
      Candidate c;
      c.name = "actuator_friction";
      c.description = "Coulomb friction inside the actuator on Xb' - Xw'";
      c.params = {linear_param("actuator_coulomb", "N", base.effects.actuator_coulomb, 0.01 * sc.max_fhyd, 0.0, 100, 0,
                               0.3 * sc.max_fhyd)};
      c.apply = [](config::Params& p, const std::vector<double>& v) { p.effects.actuator_coulomb = std::max(v[0], 0.0); };
      c.starts = {{1.0}, {3.0}, {10.0}};
      out.push_back(std::move(c));
    }
    if (sc.max_xs > 0) {
      // Class 4: an overlapped spool, no flow while |xs| < x0 (a dead zone
      // of the spool after its lag, eqs. 15-17; valve_deadband is one of the
      // voltage before it). In 1 % of the largest spool travel seen.
      Candidate c;
      c.name = "spool_overlap";
      c.description = "overlapped servovalve spool: no orifice flow while |xs| < x0";
      c.params = {linear_param("spool_overlap", "m", base.effects.spool_overlap, 0.01 * sc.max_xs, 0.0, 60, 0,
                               0.5 * sc.max_xs)};
      c.apply = [](config::Params& p, const std::vector<double>& v) { p.effects.spool_overlap = std::max(v[0], 0.0); };
      c.starts = {{1.5}, {4.0}, {12.0}};
      out.push_back(std::move(c));
    }
  }
}

}  // namespace

std::vector<Candidate> catalogue(const config::Params& base, plant::Mode mode, const DataScales& sc) {
  const bool active = mode == plant::Mode::Active;
  std::vector<Candidate> out;
  add_friction(base, active, sc, out);
  add_passive(base, active, sc, out);
  add_tyre_body_sensor(base, active, sc, out);
  add_active(base, active, sc, out);
  return out;
}

}  // namespace qcar::diagnose
