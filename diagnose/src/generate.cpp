// Measured files with hidden effects (see generate.h).
#include "qcar/diagnose/generate.h"

#include <cmath>
#include <random>

#include <fmt/format.h>

#include "qcar/plant/input.h"
#include "qcar/road/road.h"

namespace qcar::diagnose {

std::map<std::string, ColumnNoise> default_noise() {
  return {{"xr", {2e-5, 1e-5}},  {"xb", {2e-5, 1e-5}}, {"xw", {2e-5, 1e-5}}, {"fhyd", {5.0, 1.0}},
          {"p1", {2e4, 5e3}},    {"p2", {2e4, 5e3}},   {"xs", {2e-7, 1e-7}},  {"ab", {0.05, 0.01}}};
}

config::Params with_hidden_effect(config::Params p, const std::string& e, double rate, double ua_rms) {
  if (e == "body_friction") {
    // Standard Stribeck form with a stuck phase (the paper's friction family).
    p.friction.model = config::FrictionModel::Stribeck;
    p.friction.coulomb_force = 0.7 * p.friction.coulomb_force;
    p.friction.static_force = 1.25 * p.friction.breakaway_force;
    p.friction.breakaway_force = p.friction.static_force;
    p.friction.stribeck_speed = 0.7 * p.friction.stribeck_speed;
    p.friction.viscous_coefficient = 1.5 * p.friction.viscous_coefficient;
  } else if (e == "body_friction_general") {
    // The paper's general model (eq. 9) with every term 20 % off the set's values.
    p.friction.model = config::FrictionModel::General;
    p.friction.stribeck_level = 1.2 * p.friction.stribeck_level;
    p.friction.stribeck_velocity = 0.83 * p.friction.stribeck_velocity;
    p.friction.coulomb_coefficient = 1.2 * p.friction.coulomb_coefficient;
    p.friction.viscous_coefficient = 1.2 * p.friction.viscous_coefficient;
    p.friction.breakaway_force = 1.2 * p.friction.breakaway_force;
  } else if (e == "damper_asymmetry") {
    p.effects.damper_compression_coefficient = 2.0 * p.passive.damper_coefficient;
  } else if (e == "spring_nonlinearity") {
    // ks3 such that the spring is 30 % stiffer at 20 mm of travel.
    const double d = 0.4 * p.step_road.amplitude;
    p.effects.spring_cubic = 0.3 * p.passive.spring_stiffness / (d * d);
  } else if (e == "tyre_stiffness") {
    p.passive.tyre_stiffness = 0.5 * p.passive.tyre_stiffness;
  } else if (e == "tyre_liftoff") {
    p.effects.tyre_liftoff = true;
  } else if (e == "body_mass") {
    p.passive.body_mass = 1.2 * p.passive.body_mass;
  } else if (e == "sensor_delay") {
    p.effects.sensor_delay = 5.0 / rate;
  } else if (e == "sensor_gain") {
    p.effects.sensor_gain[1] = 1.05;
    p.effects.sensor_gain[2] = 0.96;
  } else if (e == "servovalve_lag") {
    p.servovalve.time_constant = 3.0 * p.servovalve.time_constant;
  } else if (e == "valve_deadband") {
    p.effects.valve_deadband = 0.15 * ua_rms;
  } else if (e == "actuator_leakage") {
    p.actuator.leakage_resistance = 0.05 * p.actuator.leakage_resistance;
  } else if (e == "bulk_modulus") {
    p.actuator.bulk_modulus = 0.3 * p.actuator.bulk_modulus;
  } else if (e == "actuator_friction") {
    p.effects.actuator_coulomb = 0.01 * p.actuator.area * p.actuator.supply_pressure;
  } else if (e != "none") {
    throw std::invalid_argument("with_hidden_effect(): unknown effect '" + e + "'");
  }
  return p;
}

recorder::MeasuredData generate(const GenerateSpec& spec) {
  if (!(spec.rate > 0 && spec.duration > 0))
    throw std::invalid_argument("diagnose::generate(): rate and duration must be > 0");
  const bool active = spec.mode == plant::Mode::Active;
  const auto noise = spec.noise.empty() ? default_noise() : spec.noise;
  auto road = road::make_road(road::RoadSpec::parse(spec.road), spec.truth, spec.rate);
  const std::size_t n = static_cast<std::size_t>(std::llround(spec.duration * spec.rate)) + 1;

  // Multisine valve voltage, phases from the seed (Schroeder-like spread).
  std::mt19937_64 gen(spec.seed);
  std::uniform_real_distribution<double> uphase(0.0, 2 * M_PI);
  std::vector<double> f, phi;
  for (int k = 0; k < spec.ua_tones; ++k) {
    const double s = spec.ua_tones > 1 ? static_cast<double>(k) / (spec.ua_tones - 1) : 0.0;
    f.push_back(spec.ua_f_low * std::pow(spec.ua_f_high / spec.ua_f_low, s));
    phi.push_back(uphase(gen));
  }
  const double amp = spec.ua_tones > 0 ? spec.ua_rms * std::sqrt(2.0 / spec.ua_tones) : 0.0;
  // Fade in over the first second so the record starts at rest.
  auto ua_at = [&](double t, double* slope) {
    double u = 0, du = 0;
    for (std::size_t k = 0; k < f.size(); ++k) {
      const double w = 2 * M_PI * f[k];
      u += amp * std::sin(w * t + phi[k]);
      du += amp * w * std::cos(w * t + phi[k]);
    }
    const double T = 1.0;
    double g = 1, dg = 0;
    if (t < T) {
      g = 0.5 * (1 - std::cos(M_PI * t / T));
      dg = 0.5 * M_PI / T * std::sin(M_PI * t / T);
    }
    if (slope) *slope = du * g + u * dg;
    return u * g;
  };

  plant::Rig rig(spec.truth, spec.mode);
  road::RoadSample a = road->next();
  rig.reset(a.t, a.xr);
  recorder::MeasuredData out;
  out.metadata["format"] = "qcar-measured/1";
  out.metadata["mode"] = plant::to_string(spec.mode);
  out.metadata["sample_rate_hz"] = fmt::format("{:.10g}", spec.rate);
  out.metadata["source"] = fmt::format("qcar diagnose-generate road={} seed={}", spec.road, spec.seed);
  out.metadata["input_hold"] = spec.ua_zoh ? "zoh" : "smooth";
  out.mode = plant::to_string(spec.mode);
  out.input_hold = spec.ua_zoh ? recorder::InputHold::Zoh : recorder::InputHold::Smooth;
  out.origin = "generated";
  out.columns = {"t", "xr", "xb", "xw", "ab"};
  if (active) out.columns.insert(out.columns.end(), {"ua", "fhyd", "p1", "p2", "xs"});
  for (const auto& c : out.columns) out.data[c].reserve(n);

  std::mt19937_64 noise_gen(spec.seed * 7919 + 17);
  std::normal_distribution<double> unit(0.0, 1.0);
  auto measure = [&](const std::string& col, double v) {
    auto it = noise.find(col);
    if (it != noise.end()) {
      if (it->second.sigma > 0) v += it->second.sigma * unit(noise_gen);
      if (it->second.quantum > 0) v = it->second.quantum * std::round(v / it->second.quantum);
    }
    out.data[col].push_back(v);
  };
  // The road displacement is the rig's own input, measured by the road
  // actuator's transducer: scaled by sensor_gain[0] but not delayed (the
  // sensor_delay effect is the body and wheel transducers' lag behind it).
  const double g_xr = spec.truth.effects.sensor_gain[0];
  auto record = [&](double t, double ua, double xr_in) {
    const plant::Sensors s = rig.sensors();
    out.data["t"].push_back(t);
    measure("xr", g_xr * xr_in);
    measure("xb", s.xb);
    measure("xw", s.xw);
    measure("ab", s.ab);
    if (active) {
      // The command as sent: a controller's output is known exactly.
      out.data["ua"].push_back(ua);
      measure("fhyd", s.fhyd);
      measure("p1", s.p1);
      measure("p2", s.p2);
      measure("xs", s.xs);
    }
  };
  double du0 = 0;
  double u0 = active ? ua_at(a.t, &du0) : 0.0;
  record(a.t, u0, a.xr);
  for (std::size_t i = 1; i < n; ++i) {
    const road::RoadSample b = road->next();
    double du1 = 0;
    const double u1 = active ? ua_at(b.t, &du1) : 0.0;
    const plant::Hermite xr{a.t, b.t, a.xr, b.xr, a.vr, b.vr};
    const plant::Hermite ua = spec.ua_zoh ? plant::Hermite::hold(a.t, b.t, u0) : plant::Hermite{a.t, b.t, u0, u1, du0, du1};
    rig.advance(xr, ua);
    record(b.t, u1, b.xr);
    a = b;
    u0 = u1;
    du0 = du1;
  }
  return out;
}

}  // namespace qcar::diagnose
