// The catalogue of candidate effects (see catalogue.h).
#include "qcar/diagnose/catalogue.h"

#include <algorithm>
#include <cmath>

namespace qcar::diagnose {

double ParamSpec::value(double z) const { return kind == ParamKind::Log ? x0 * std::exp(z) : x0 + scale * z; }

namespace {

// Log-spaced multiplicative starts for a one-parameter Log candidate.
std::vector<std::vector<double>> log_starts(std::initializer_list<double> factors) {
  std::vector<std::vector<double>> s;
  for (double f : factors) s.push_back({std::log(f)});
  return s;
}

ParamSpec log_param(std::string name, std::string unit, double x0, double lo_factor, double hi_factor) {
  return {std::move(name), std::move(unit), ParamKind::Log, x0, 1.0, std::log(lo_factor), std::log(hi_factor)};
}

}  // namespace

std::vector<std::string> catalogue_names() {
  return {"body_friction", "damper_asymmetry", "spring_nonlinearity", "tyre_stiffness", "tyre_liftoff",
          "body_mass",     "sensor_delay",     "sensor_gain",         "servovalve_lag",  "valve_deadband",
          "actuator_leakage", "bulk_modulus",  "actuator_friction"};
}

std::vector<Candidate> catalogue(const config::Params& base, plant::Mode mode, const DataScales& sc) {
  const bool active = mode == plant::Mode::Active;
  std::vector<Candidate> out;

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
                log_param("viscous_coefficient", "N s/m", std::max(f.viscous_coefficient, 1e-3), 1e-4, 1e2)};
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
    // makes the cost of the breakaway force rugged far from its minimum.
    for (double f1 : {0.5, 1.0, 1.6})
      for (double f2 : {0.5, 1.5, 3.0}) c.starts.push_back({std::log(f1), std::log(f2), 0.0, 0.0});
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
                log_param("viscous_coefficient", "N s/m", std::max(f.viscous_coefficient, 1e-3), 1e-4, 1e2),
                log_param("breakaway_force", "N", std::max(f.breakaway_force, 1e-3), 1e-3, 1e2)};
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
  if (!active) {
    Candidate c;
    c.name = "damper_asymmetry";
    c.description = "damper coefficient differs in compression (Xw' - Xb' > 0) from rebound";
    c.params = {log_param("damper_compression_coefficient", "N s/m", base.passive.damper_coefficient, 0.05, 20)};
    c.apply = [](config::Params& p, const std::vector<double>& v) { p.effects.damper_compression_coefficient = v[0]; };
    c.starts = log_starts({0.5, 0.8, 1.25, 2.0});
    out.push_back(std::move(c));
  }
  if (!active && sc.max_travel > 0) {
    // ks3 in units of ks / travel^2: z = 1 doubles the spring force at full travel.
    Candidate c;
    c.name = "spring_nonlinearity";
    c.description = "cubic spring term: F = ks d + ks3 d^3";
    c.params = {{"spring_cubic", "N/m^3", ParamKind::Linear, base.effects.spring_cubic,
                 base.passive.spring_stiffness / (sc.max_travel * sc.max_travel), -0.9, 20}};
    c.apply = [](config::Params& p, const std::vector<double>& v) { p.effects.spring_cubic = v[0]; };
    c.starts = {{-0.3}, {0.1}, {0.3}, {1.0}};
    out.push_back(std::move(c));
  }
  {
    Candidate c;
    c.name = "tyre_stiffness";
    c.description = "tyre stiffness kt differs from the parameter set";
    c.params = {log_param("tyre_stiffness", "N/m", base.passive.tyre_stiffness, 0.05, 20)};
    c.apply = [](config::Params& p, const std::vector<double>& v) { p.passive.tyre_stiffness = v[0]; };
    c.starts = log_starts({0.3, 0.6, 1.5, 3.0});
    out.push_back(std::move(c));
  }
  if (!base.effects.tyre_liftoff) {
    Candidate c;
    c.name = "tyre_liftoff";
    c.description = "the tyre cannot pull the wheel down: contact is lost when the static load is exceeded";
    c.apply = [](config::Params& p, const std::vector<double>&) { p.effects.tyre_liftoff = true; };
    out.push_back(std::move(c));
  }
  {
    Candidate c;
    c.name = "body_mass";
    c.description = "body mass Mb differs from the parameter set";
    c.params = {log_param("body_mass", "kg", base.passive.body_mass, 0.2, 5)};
    c.apply = [](config::Params& p, const std::vector<double>& v) { p.passive.body_mass = v[0]; };
    c.starts = log_starts({0.8, 0.9, 1.1, 1.25});
    out.push_back(std::move(c));
  }
  {
    // Delay in samples of the file (scale = sample step).
    Candidate c;
    c.name = "sensor_delay";
    c.description = "the displacement sensors report late";
    c.params = {{"sensor_delay", "s", ParamKind::Linear, base.effects.sensor_delay, sc.step, 0.0, 200.0}};
    c.apply = [](config::Params& p, const std::vector<double>& v) { p.effects.sensor_delay = std::max(v[0], 0.0); };
    c.starts = {{1.0}, {3.0}, {10.0}, {30.0}};
    out.push_back(std::move(c));
  }
  {
    Candidate c;
    c.name = "sensor_gain";
    c.description = "the body and wheel displacement sensors are mis-scaled";
    c.params = {{"sensor_gain_xb", "-", ParamKind::Linear, base.effects.sensor_gain[1], 0.05, -10, 10},
                {"sensor_gain_xw", "-", ParamKind::Linear, base.effects.sensor_gain[2], 0.05, -10, 10}};
    c.apply = [](config::Params& p, const std::vector<double>& v) {
      p.effects.sensor_gain[1] = v[0];
      p.effects.sensor_gain[2] = v[1];
    };
    c.starts = {{0.0, 0.0}, {-2.0, -2.0}, {2.0, 2.0}};
    out.push_back(std::move(c));
  }
  if (active) {
    {
      Candidate c;
      c.name = "servovalve_lag";
      c.description = "servovalve time constant tau_a differs (eq. 15)";
      c.params = {log_param("time_constant", "s", base.servovalve.time_constant, 0.02, 50)};
      c.apply = [](config::Params& p, const std::vector<double>& v) { p.servovalve.time_constant = v[0]; };
      c.starts = log_starts({0.3, 0.6, 1.6, 3.0});
      out.push_back(std::move(c));
    }
    if (sc.max_ua > 0) {
      Candidate c;
      c.name = "valve_deadband";
      c.description = "servovalve dead band: |ua| below it moves no spool";
      c.params = {{"valve_deadband", "V", ParamKind::Linear, base.effects.valve_deadband, 0.01 * sc.max_ua, 0.0, 60}};
      c.apply = [](config::Params& p, const std::vector<double>& v) { p.effects.valve_deadband = std::max(v[0], 0.0); };
      c.starts = {{1.0}, {3.0}, {10.0}};
      out.push_back(std::move(c));
    }
    {
      Candidate c;
      c.name = "actuator_leakage";
      c.description = "cross-port leakage resistance Ria differs (eqs. 21-22)";
      c.params = {log_param("leakage_resistance", "Pa s/m^3", base.actuator.leakage_resistance, 1e-3, 1e3)};
      c.apply = [](config::Params& p, const std::vector<double>& v) { p.actuator.leakage_resistance = v[0]; };
      c.starts = log_starts({0.03, 0.1, 0.3, 3.0});
      out.push_back(std::move(c));
    }
    {
      Candidate c;
      c.name = "bulk_modulus";
      c.description = "effective bulk modulus beta_e differs (eqs. 21-22)";
      c.params = {log_param("bulk_modulus", "Pa", base.actuator.bulk_modulus, 0.02, 50)};
      c.apply = [](config::Params& p, const std::vector<double>& v) { p.actuator.bulk_modulus = v[0]; };
      c.starts = log_starts({0.3, 0.6, 1.6, 3.0});
      out.push_back(std::move(c));
    }
    if (sc.max_fhyd > 0) {
      Candidate c;
      c.name = "actuator_friction";
      c.description = "Coulomb friction inside the actuator on Xb' - Xw'";
      c.params = {{"actuator_coulomb", "N", ParamKind::Linear, base.effects.actuator_coulomb, 0.01 * sc.max_fhyd, 0.0, 100}};
      c.apply = [](config::Params& p, const std::vector<double>& v) { p.effects.actuator_coulomb = std::max(v[0], 0.0); };
      c.starts = {{1.0}, {3.0}, {10.0}};
      out.push_back(std::move(c));
    }
  }
  return out;
}

}  // namespace qcar::diagnose
