// Diagnosis of data the project's own code did not make (issue 13): a small
// independent simulator of the passive 1/4-car - its own equations, its own
// fixed-step RK4, its own road and noise - with each effect in a form the
// catalogue does not have (a LuGre bristle friction, one transducer late, a
// damper whose two sides both differ, a unilateral tyre whose damping goes
// with its spring, an outside force no candidate has), at two magnitudes
// (one near the detection limit), three or more noise seeds, noise from
// 1e-5 to 5e-5 m, sample rates from 500 Hz to 2 kHz, white and coloured
// noise and a slow drift. Each case says what the right verdict is and
// asserts it; fitted-value bands exclude the nominal value.
//
// Nothing of qcar's plant, road or generator is used to make the data: only
// the reference parameter values (the nominal rig) are read from config.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "qcar/config/load.h"
#include "qcar/diagnose/diagnose.h"

namespace qcar::diagnose {
namespace {

// ---- The independent rig -------------------------------------------------

struct Truth {
  // Damper: force c (Xw' - Xb') with c = comp when compressing (Xw' > Xb').
  double damper_comp = 0, damper_reb = 0;  // 0 = nominal
  bool unilateral_tyre = false;            // contact force (spring + damping + load) >= 0
  // LuGre bristle friction on the body (sigma0 z + sigma1 z' + sigma2 v).
  double lugre_fc = 0, lugre_fs = 0, lugre_vs = 0.01, lugre_s0 = 2e5, lugre_s1 = 600, lugre_s2 = 0;
  double delay_xw = 0, delay_xb = 0;       // [s] transducer delay
  double shaker = 0, shaker_hz = 7.0;      // [N] outside sinusoidal force on the body
  // Karnopp friction on the body: stuck while |Xb'| < 1e-4 m/s and the other
  // forces stay below the breakaway fs; sliding sign(v) (fc + (fs - fc)
  // exp(-(v/vs)^2)) + visc v. 0 = off.
  double karnopp_fc = 0, karnopp_fs = 0, karnopp_vs = 0.01, karnopp_visc = 0;
};

struct Noise {
  double sigma = 2e-5;  // [m] on xr, xb, xw
  double ar1 = 0;       // coloured: e_k = ar1 e_{k-1} + w_k (stationary std sigma)
  // Coloured otherwise: white noise through `filter_order` cascaded
  // continuous first-order low-passes of time constant filter_tau [s]
  // (a filtered transducer), run at the rig's integration step and then
  // sampled, scaled to std sigma. 0 = off.
  double filter_tau = 0;
  int filter_order = 1;
  double drift = 0;     // [m] linear drift of xb and xw over the record
  bool quantise = true; // to 1 um, as a transducer's resolution (off: noise-free data)
};

struct Record {
  double rate = 1000, duration = 4.0;
  std::uint64_t seed = 1;
  Truth truth;
  Noise noise;
  // Road: sum of sines (amplitude [m], frequency [Hz]) and half-cosine bumps.
  double road_rms = 4e-3;
  double bump = 0, bump_width = 0.05;  // [m], [s]; bumps at 1.2 s, 2.2 s, 3.2 s ...
  // Steps: 0 -> +step -> 0 -> -step -> 0 ..., one every step_hold s from
  // 0.8 s, each a raised-cosine ramp of step_ramp s (long stuck phases).
  double step = 0, step_hold = 1.5, step_ramp = 0.15;
};

// Road displacement and slope at t (smooth).
struct Road {
  std::vector<double> a, w, phi;
  double bump = 0, width = 0.05;
  double step = 0, hold = 1.5, ramp = 0.15;
  explicit Road(const Record& r)
      : bump(r.bump), width(r.bump_width), step(r.step), hold(r.step_hold), ramp(r.step_ramp) {
    std::mt19937_64 g(r.seed * 31 + 7);
    std::uniform_real_distribution<double> u(0, 2 * M_PI);
    const int k = 9;
    for (int i = 0; i < k; ++i) {
      const double f = 0.4 * std::pow(12.0 / 0.4, i / (k - 1.0));
      w.push_back(2 * M_PI * f);
      // Amplitudes falling with frequency (a road's spectrum).
      a.push_back(1.0 / std::sqrt(f));
      phi.push_back(u(g));
    }
    double s = 0;
    for (double v : a) s += 0.5 * v * v;
    for (double& v : a) v *= r.road_rms / std::sqrt(s);
  }
  // The step sequence's level and slope at t.
  void steps_at(double t, double* x, double* v) const {
    static constexpr double kLevels[] = {0, 1, 0, -1};
    if (step <= 0 || t < 0.8) return;
    const double u = t - 0.8;
    const long k = static_cast<long>(std::floor(u / hold));
    const double from = kLevels[k % 4], to = kLevels[(k + 1) % 4];
    const double tau = u - static_cast<double>(k) * hold;
    if (tau < ramp) {
      const double ph = M_PI * tau / ramp;
      *x += step * (from + (to - from) * 0.5 * (1 - std::cos(ph)));
      *v += step * (to - from) * 0.5 * M_PI / ramp * std::sin(ph);
    } else {
      *x += step * to;
    }
  }
  void at(double t, double* x, double* v) const {
    // Fade in over the first 0.5 s so the rig starts at rest.
    const double T = 0.5;
    const double g = t < T ? 0.5 * (1 - std::cos(M_PI * t / T)) : 1.0;
    const double dg = t < T ? 0.5 * M_PI / T * std::sin(M_PI * t / T) : 0.0;
    double s = 0, ds = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
      s += a[i] * std::sin(w[i] * t + phi[i]);
      ds += a[i] * w[i] * std::cos(w[i] * t + phi[i]);
    }
    *x = g * s;
    *v = g * ds + dg * s;
    steps_at(t, x, v);
    if (bump > 0) {
      for (double t0 = 1.2; t0 < 60; t0 += 1.0) {
        if (t >= t0 && t <= t0 + width) {
          const double ph = 2 * M_PI * (t - t0) / width;
          *x += 0.5 * bump * (1 - std::cos(ph));
          *v += 0.5 * bump * 2 * M_PI / width * std::sin(ph);
        }
      }
    }
  }
};

// State: xb, vb, xw, vw, z (LuGre bristle).
using State = std::array<double, 5>;

recorder::MeasuredData simulate(const Record& rec) {
  const config::Params nom = config::reference_params();
  const double Mb = nom.passive.body_mass, Mw = nom.passive.wheel_mass;
  const double ks = nom.passive.spring_stiffness, bd = nom.passive.damper_coefficient;
  const double kt = nom.passive.tyre_stiffness, bt = nom.passive.tyre_damping;
  const double F0 = (Mb + Mw) * nom.model.gravity;  // static tyre load
  const Truth& T = rec.truth;
  const Road road(rec);
  auto deriv = [&](double t, const State& y, State& dy) {
    double xr, vr;
    road.at(t, &xr, &vr);
    const double d = y[2] - y[0], dv = y[3] - y[1];
    double c = bd;
    if (dv > 0 && T.damper_comp > 0) c = T.damper_comp;
    if (dv < 0 && T.damper_reb > 0) c = T.damper_reb;
    const double fs = ks * d + c * dv;
    double ft = kt * (xr - y[2]) + bt * (vr - y[3]);
    if (T.unilateral_tyre && F0 + ft < 0) ft = -F0;
    double ff = 0, dz = 0;
    if (T.lugre_fc > 0) {
      const double v = y[1];
      const double gv = T.lugre_fc + (T.lugre_fs - T.lugre_fc) * std::exp(-(v / T.lugre_vs) * (v / T.lugre_vs));
      dz = v - T.lugre_s0 * std::abs(v) * y[4] / gv;
      ff = T.lugre_s0 * y[4] + T.lugre_s1 * dz + T.lugre_s2 * v;
    }
    const double fx = T.shaker * std::sin(2 * M_PI * T.shaker_hz * t);
    if (T.karnopp_fs > 0) {
      const double v = y[1], other = fs + fx;
      constexpr double kStick = 1e-4;  // [m/s]
      if (std::abs(v) < kStick && std::abs(other) <= T.karnopp_fs) {
        ff = other + Mb * v / 2e-4;  // held: the bearing takes the load and stops the drift
      } else if (std::abs(v) < kStick) {
        ff = (other > 0 ? 1.0 : -1.0) * T.karnopp_fs;
      } else {
        const double g = T.karnopp_fc + (T.karnopp_fs - T.karnopp_fc) * std::exp(-(v / T.karnopp_vs) * (v / T.karnopp_vs));
        ff = (v > 0 ? 1.0 : -1.0) * g + T.karnopp_visc * v;
      }
    }
    dy[0] = y[1];
    dy[1] = (fs - ff + fx) / Mb;
    dy[2] = y[3];
    dy[3] = (-fs + ft) / Mw;
    dy[4] = dz;
  };
  const int sub = std::max(1, static_cast<int>(std::lround(20000.0 / rec.rate)));  // RK4 at ~20 kHz
  const double dt = 1.0 / rec.rate, h = dt / sub;
  const std::size_t n = static_cast<std::size_t>(std::llround(rec.duration * rec.rate)) + 1;
  // A fine history of the true xb, xw for the transducer delays.
  const int delay_xb = static_cast<int>(std::lround(T.delay_xb / h));
  const int delay_xw = static_cast<int>(std::lround(T.delay_xw / h));
  std::vector<double> hist_xb, hist_xw;
  State y{};
  double t = 0;
  hist_xb.push_back(0);
  hist_xw.push_back(0);
  std::vector<double> xb_true(n), xw_true(n), xr_true(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (i > 0) {
      for (int s = 0; s < sub; ++s) {
        State k1, k2, k3, k4, tmp;
        deriv(t, y, k1);
        for (int j = 0; j < 5; ++j) tmp[j] = y[j] + 0.5 * h * k1[j];
        deriv(t + 0.5 * h, tmp, k2);
        for (int j = 0; j < 5; ++j) tmp[j] = y[j] + 0.5 * h * k2[j];
        deriv(t + 0.5 * h, tmp, k3);
        for (int j = 0; j < 5; ++j) tmp[j] = y[j] + h * k3[j];
        deriv(t + h, tmp, k4);
        for (int j = 0; j < 5; ++j) y[j] += h / 6 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j]);
        t += h;
        hist_xb.push_back(y[0]);
        hist_xw.push_back(y[2]);
      }
    }
    const long m = static_cast<long>(hist_xb.size()) - 1;
    xb_true[i] = hist_xb[static_cast<std::size_t>(std::max(0L, m - delay_xb))];
    xw_true[i] = hist_xw[static_cast<std::size_t>(std::max(0L, m - delay_xw))];
    double vr;
    road.at(static_cast<double>(i) * dt, &xr_true[i], &vr);
  }
  // Measurement noise: white or AR(1), plus a drift; quantised at 1 um.
  std::mt19937_64 g(rec.seed * 7919 + 3);
  std::normal_distribution<double> unit(0, 1);
  const double rho = rec.noise.ar1;
  auto filtered_series = [&](bool drift) {
    // Exact discretisation of each low-pass over the fine step h.
    const double a = std::exp(-h / rec.noise.filter_tau);
    std::vector<double> x(static_cast<std::size_t>(rec.noise.filter_order), 0.0), e(n);
    for (int warm = 0; warm < 20 * static_cast<int>(rec.noise.filter_tau / h) + 100; ++warm) {
      double in = unit(g);
      for (double& xi : x) in = xi = a * xi + (1 - a) * in;
    }
    for (std::size_t i = 0; i < n; ++i) {
      for (int s = 0; s < sub; ++s) {
        double in = unit(g);
        for (double& xi : x) in = xi = a * xi + (1 - a) * in;
      }
      e[i] = x.back();
    }
    double acc = 0;
    for (double v : e) acc += v * v;
    const double k = rec.noise.sigma / std::sqrt(acc / static_cast<double>(n));
    for (std::size_t i = 0; i < n; ++i)
      e[i] = k * e[i] + (drift ? rec.noise.drift * static_cast<double>(i) / static_cast<double>(n - 1) : 0.0);
    return e;
  };
  auto noise_series = [&](bool drift) {
    if (rec.noise.filter_tau > 0) return filtered_series(drift);
    std::vector<double> e(n);
    double prev = rec.noise.sigma * unit(g);
    for (std::size_t i = 0; i < n; ++i) {
      const double w = rec.noise.sigma * std::sqrt(1 - rho * rho) * unit(g);
      prev = rho * prev + w;
      e[i] = prev + (drift ? rec.noise.drift * static_cast<double>(i) / static_cast<double>(n - 1) : 0.0);
    }
    return e;
  };
  auto exr = noise_series(false), exb = noise_series(true), exw = noise_series(true);
  auto q = [&](double v) { return rec.noise.quantise ? 1e-6 * std::round(v / 1e-6) : v; };
  recorder::MeasuredData m;
  m.metadata["format"] = "qcar-measured/1";
  m.metadata["mode"] = "passive";
  m.mode = "passive";
  m.origin = "independent RK4 rig";
  m.columns = {"t", "xr", "xb", "xw"};
  for (std::size_t i = 0; i < n; ++i) {
    m.data["t"].push_back(static_cast<double>(i) * dt);
    m.data["xr"].push_back(q(xr_true[i] + exr[i]));
    m.data["xb"].push_back(q(xb_true[i] + exb[i]));
    m.data["xw"].push_back(q(xw_true[i] + exw[i]));
  }
  return m;
}

// ---- The independent active rig ------------------------------------------
//
// The active rig of the paper written out again (eqs. 15-25: servovalve lag,
// orifice flows switched on the spool direction, chamber pressures with
// cross-port leakage, actuator force through the inclined linkage), plain
// velocities instead of qcar's momentum form, the same fixed-step RK4, the
// command held over each sample (a DAC), and an overlapped spool: no
// orifice flow while |xs| < x0, after the spool's lag (the electronic dead
// zone of valve_deadband acts on the voltage before it).

struct ActiveRecord {
  double rate = 1000, duration = 3.0;
  std::uint64_t seed = 1;
  double overlap = 0;     // [m] x0 of the lapped spool (0: critically lapped)
  double ua_rms = 0.3;    // [V] multisine command
  double sigma = 2e-5;    // [m] displacement noise; pressures 2e4 Pa, force 5 N
  double ar1 = 0;         // displacement noise AR(1): e_k = ar1 e_{k-1} + w_k (stationary std sigma)
  double road_rms = 1e-3;
  // Closed loop: the command is the multisine minus feedback_gain [V/m]
  // times the measured suspension travel xb - xw, computed from the noisy
  // samples and held by the DAC (input_hold: zoh). 0 = open loop.
  double feedback_gain = 0;
  // Karnopp friction on the body (stuck below 1e-4 m/s while the actuator's
  // force stays under fs; sliding sign(v) (fc + (fs - fc) exp(-(v/0.01)^2))).
  double friction_fc = 0, friction_fs = 0;
};

recorder::MeasuredData simulate_active(const ActiveRecord& rec) {
  const config::Params P = config::reference_params();
  const auto& ps = P.passive;
  const auto& ac = P.actuator;
  const auto& sv = P.servovalve;
  const double Mb = ps.body_mass, Mw = ps.wheel_mass + (P.model.add_tyre_mass ? ps.tyre_mass : 0.0);
  const double kt = ps.tyre_stiffness, bt = ps.tyre_damping;
  const double a0 = ac.angle * M_PI / 180, L = P.model.linkage_length;
  const double Psa = ac.supply_pressure, Ac = ac.area, V = ac.chamber_volume, be = ac.bulk_modulus;
  Record road_rec;
  road_rec.seed = rec.seed;
  road_rec.road_rms = rec.road_rms;
  const Road road(road_rec);
  // The command: tones 0.4-14 Hz, random phases, faded in like the road.
  std::mt19937_64 g(rec.seed * 131 + 5);
  std::uniform_real_distribution<double> u01(0, 2 * M_PI);
  std::vector<double> uf, uphi;
  for (int i = 0; i < 10; ++i) {
    uf.push_back(0.4 * std::pow(14.0 / 0.4, i / 9.0));
    uphi.push_back(u01(g));
  }
  auto ua_at = [&](double t) {
    double s = 0;
    for (std::size_t i = 0; i < uf.size(); ++i) s += std::sin(2 * M_PI * uf[i] * t + uphi[i]);
    const double fade = t < 0.5 ? 0.5 * (1 - std::cos(M_PI * t / 0.5)) : 1.0;
    return fade * rec.ua_rms * std::sqrt(2.0 / static_cast<double>(uf.size())) * s;
  };
  auto opening = [&](double xs) {  // the lapped spool's orifice opening: none inside the lap
    if (rec.overlap <= 0) return xs;
    return (xs < 0 ? -1.0 : 1.0) * std::max(std::abs(xs) - rec.overlap, 0.0);
  };
  auto ssqrt = [](double x) { return x < 0 ? -std::sqrt(-x) : std::sqrt(x); };
  // State: xs, P1, P2, xb, vb, xw, vw.
  using S = std::array<double, 7>;
  auto deriv = [&](double t, double ua, const S& y, S& dy, double* fhyd_out, double* ab_out) {
    double xr, vr;
    road.at(t, &xr, &vr);
    const double volts = std::clamp(sv.da_gain * sv.forward_gain * ua, -sv.voltage_limit, sv.voltage_limit);
    dy[0] = (sv.spool_gain * volts - y[0]) / sv.time_constant;  // eq. 15
    const double xe = opening(y[0]);
    double Q1, Q2;  // eqs. 16-17
    if (xe >= 0) {
      Q1 = sv.flow_constant * xe * ssqrt(Psa - y[1]);
      Q2 = sv.flow_constant * xe * ssqrt(y[2]);
    } else {
      Q1 = sv.flow_constant * xe * ssqrt(y[1]);
      Q2 = sv.flow_constant * xe * ssqrt(Psa - y[2]);
    }
    double ca = std::cos(a0);  // the linkage's inclination (eqs. 24-25)
    if (P.model.delta_alpha_geometry) {
      const double X = L * std::cos(a0) + (y[3] - y[5]), Y = L * std::sin(a0);
      ca = X / std::hypot(X, Y);
    }
    const double rel = y[4] - y[6];
    const double qv = (P.model.cos_on_volume_rate ? ca : 1.0) * Ac * rel;
    const double leak = (y[1] - y[2]) / ac.leakage_resistance;
    dy[1] = be / V * (Q1 - qv - leak);  // eq. 21
    dy[2] = be / V * (qv + leak - Q2);  // eq. 22
    const double fhyd = Ac * (y[1] - y[2]);  // eq. 23
    const double fs = fhyd * ca - (P.model.cos_on_viscous ? ca : 1.0) * ac.viscous_damping * rel;  // eq. 24
    double ff = 0;
    if (rec.friction_fs > 0) {
      const double v = y[4];
      if (std::abs(v) < 1e-4 && std::abs(fs) <= rec.friction_fs) ff = fs + Mb * v / 2e-4;
      else if (std::abs(v) < 1e-4) ff = (fs > 0 ? 1.0 : -1.0) * rec.friction_fs;
      else ff = (v > 0 ? 1.0 : -1.0) * (rec.friction_fc + (rec.friction_fs - rec.friction_fc) * std::exp(-(v / 0.01) * (v / 0.01)));
    }
    dy[3] = y[4];
    dy[4] = (fs - ff) / Mb;
    dy[5] = y[6];
    dy[6] = (-fs + kt * (xr - y[5]) + bt * (vr - y[6])) / Mw;  // eq. 25
    if (fhyd_out) *fhyd_out = fhyd;
    if (ab_out) *ab_out = dy[4];
  };
  const int sub = std::max(1, static_cast<int>(std::lround(40000.0 / rec.rate)));
  const double dt = 1.0 / rec.rate, h = dt / sub;
  const std::size_t n = static_cast<std::size_t>(std::llround(rec.duration * rec.rate)) + 1;
  S y{0, 0.5 * Psa, 0.5 * Psa, 0, 0, 0, 0};
  std::mt19937_64 ng(rec.seed * 7919 + 11);
  std::normal_distribution<double> unit(0, 1);
  auto q = [](double v, double lsb) { return lsb * std::round(v / lsb); };
  recorder::MeasuredData m;
  m.metadata["format"] = "qcar-measured/1";
  m.metadata["mode"] = "active";
  m.metadata["input_hold"] = "zoh";
  m.mode = "active";
  m.input_hold = recorder::InputHold::Zoh;
  m.origin = "independent RK4 active rig";
  m.columns = {"t", "xr", "xb", "xw", "ua", "fhyd", "p1", "p2"};
  double t = 0;
  std::array<double, 3> disp_noise{};  // xr, xb, xw
  for (std::size_t i = 0; i < n; ++i) {
    double xr, vr, fhyd;
    road.at(t, &xr, &vr);
    for (double& d : disp_noise)
      d = i == 0 ? rec.sigma * unit(ng) : rec.ar1 * d + rec.sigma * std::sqrt(1 - rec.ar1 * rec.ar1) * unit(ng);
    const double xb_meas = q(y[3] + disp_noise[1], 1e-6), xw_meas = q(y[5] + disp_noise[2], 1e-6);
    // What the DAC holds over [t_i, t_i+1]: the controller's output from this sample.
    const double ua = q(ua_at(t) - rec.feedback_gain * (xb_meas - xw_meas), 1e-4);
    S dy;
    deriv(t, ua, y, dy, &fhyd, nullptr);
    m.data["t"].push_back(t);
    m.data["xr"].push_back(q(xr + disp_noise[0], 1e-6));
    m.data["xb"].push_back(xb_meas);
    m.data["xw"].push_back(xw_meas);
    m.data["ua"].push_back(ua);
    m.data["fhyd"].push_back(fhyd + 5.0 * unit(ng));
    m.data["p1"].push_back(y[1] + 2e4 * unit(ng));
    m.data["p2"].push_back(y[2] + 2e4 * unit(ng));
    for (int k = 0; k < sub && i + 1 < n; ++k) {
      S k1, k2, k3, k4, tmp;
      deriv(t, ua, y, k1, nullptr, nullptr);
      for (int j = 0; j < 7; ++j) tmp[j] = y[j] + 0.5 * h * k1[j];
      deriv(t + 0.5 * h, ua, tmp, k2, nullptr, nullptr);
      for (int j = 0; j < 7; ++j) tmp[j] = y[j] + 0.5 * h * k2[j];
      deriv(t + 0.5 * h, ua, tmp, k3, nullptr, nullptr);
      for (int j = 0; j < 7; ++j) tmp[j] = y[j] + h * k3[j];
      deriv(t + h, ua, tmp, k4, nullptr, nullptr);
      for (int j = 0; j < 7; ++j) y[j] += h / 6 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j]);
      t += h;
    }
    t = static_cast<double>(i + 1) * dt;
  }
  return m;
}

// Diagnoses a record against the nominal parameter set. QCAR_INDEPENDENT_DUMP=DIR
// writes each record as a measured-data CSV (to diagnose it with another
// build of qcar, for before/after figures); QCAR_DIAGNOSE_VERBOSE prints
// the diagnosis as it goes.
Result diagnose_record(const recorder::MeasuredData& m, plant::Mode mode) {
  if (const char* dir = std::getenv("QCAR_INDEPENDENT_DUMP")) {
    static int k = 0;
    recorder::write_measured_csv(fmt::format("{}/{}-{}-{}.csv", dir, plant::to_string(mode),
                                             ::testing::UnitTest::GetInstance()->current_test_info()->name(), k++),
                                 m);
  }
  Options o;
  // QCAR_DIAGNOSE_WHITE_NOISE: the white noise model (figures before the colour was modelled).
  o.noise_colour = std::getenv("QCAR_DIAGNOSE_WHITE_NOISE") == nullptr;
  if (std::getenv("QCAR_DIAGNOSE_VERBOSE") != nullptr)
    o.progress = [](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); };
  return run_diagnosis(m, mode, config::reference_params(), o);
}

Result diagnose_active(const ActiveRecord& rec) { return diagnose_record(simulate_active(rec), plant::Mode::Active); }
Result diagnose(const Record& rec) { return diagnose_record(simulate(rec), plant::Mode::Passive); }

double param(const CandidateReport& c, const std::string& name) {
  for (const auto& p : c.params)
    if (p.name == name) return p.value;
  ADD_FAILURE() << c.name << " has no parameter " << name;
  return NAN;
}

std::string names(const Result& r) {
  std::string s;
  for (const auto& c : r.causes) s += c.name + " ";
  return s;
}

// ---- Cases ---------------------------------------------------------------

const double kBd = config::reference_params().passive.damper_coefficient;

// Class 1: nothing hidden, white noise at the top of the range passed
// through the model by the measured road: right verdict nothing_missing.
TEST(IndependentRig, CleanWhiteNoiseIsNothingMissing) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    Record r;
    r.seed = seed;
    r.rate = seed == 1 ? 500 : (seed == 2 ? 1000 : 2000);
    r.duration = 3.0;
    r.noise.sigma = seed == 3 ? 1e-5 : 5e-5;
    const auto res = diagnose(r);
    EXPECT_EQ(res.verdict, Verdict::NothingMissing) << "seed " << seed << ": " << res.summary;
    EXPECT_TRUE(res.causes.empty()) << names(res);
    for (const auto& c : res.baseline) EXPECT_GT(c.whiteness.p_value, 1e-3) << to_string(c.channel);
  }
}

// Clean records whose sensor noise is correlated in time, as a filtered
// transducer's is: AR(1) at 0.5-0.85, and white noise through one or two
// continuous low-passes (a form the noise model, white + AR(1), does not
// have), 250 Hz to 2 kHz, 1e-5 to 5e-5 m. Nothing is missing: the floor and
// the whiteness are judged against the noise's own colour, not white noise.
TEST(IndependentRig, CleanColouredNoiseIsNothingMissing) {
  struct C {
    double rate, sigma, ar1, tau;
    int order;
    std::uint64_t seed;
  };
  for (const C c : {C{1000, 2e-5, 0.7, 0, 1, 41}, C{250, 5e-5, 0.5, 0, 1, 42}, C{2000, 1e-5, 0.85, 0, 1, 43},
                    C{1000, 3e-5, 0, 1.5e-3, 2, 44}, C{500, 2e-5, 0, 2e-3, 1, 45}}) {
    SCOPED_TRACE(fmt::format("{} Hz, sigma {}, AR(1) {}, low-pass {} s x{}, seed {}", c.rate, c.sigma, c.ar1, c.tau,
                             c.order, c.seed));
    Record r;
    r.seed = c.seed;
    r.rate = c.rate;
    r.duration = 3.0;
    r.noise.sigma = c.sigma;
    r.noise.ar1 = c.ar1;
    r.noise.filter_tau = c.tau;
    r.noise.filter_order = c.order;
    const auto res = diagnose(r);
    EXPECT_EQ(res.verdict, Verdict::NothingMissing) << res.summary;
    EXPECT_TRUE(res.causes.empty()) << names(res);
    // Judged against the noise's own colour, the held-out residual is white;
    // a low-pass's sampled form is not quite the model's (white + AR), so
    // there only the verdict's structured fraction is asked.
    for (const auto& ch : res.baseline) {
      if (c.tau == 0) EXPECT_GT(ch.whiteness.p_value, 1e-3) << to_string(ch.channel);
      EXPECT_LT(ch.whiteness.structured_fraction, 0.1) << to_string(ch.channel);
    }
    // The noise model saw the colour: the displacement channels' noise is
    // coloured, and its level is the noise's own (the white-noise difference
    // estimate would be 0.3-0.7 of it).
    for (const auto& nm : res.noise) {
      if (nm.channel != "xb" && nm.channel != "xw") continue;
      EXPECT_TRUE(nm.sensor.coloured) << nm.channel;
      EXPECT_NEAR(nm.sensor.std(), c.sigma, 0.3 * c.sigma) << nm.channel;
    }
  }
}

// Issue 16 item 3: noise-free data from another simulator (a fixed-step RK4
// at 20 kHz, no road velocity column: the input between samples must be
// reconstructed) - recognised as noise-free, nothing missing, no cause; at
// 500 Hz with bumps the reconstruction error is largest.
TEST(IndependentRig, NoiseFreeIsNothingMissing) {
  for (const double rate : {500.0, 1000.0}) {
    Record r;
    r.seed = 8;
    r.rate = rate;
    r.duration = 3.0;
    r.noise.sigma = 0;
    r.noise.quantise = false;
    r.bump = rate < 1000 ? 0.01 : 0.0;
    const auto res = diagnose(r);
    EXPECT_TRUE(res.noise_free) << rate << " Hz: " << res.summary;
    EXPECT_EQ(res.verdict, Verdict::NothingMissing) << rate << " Hz: " << res.summary;
    EXPECT_TRUE(res.causes.empty()) << names(res);
  }
}

// Class 2: the wheel transducer alone 4 ms late (and near the limit: 1 ms
// at 2 kHz; and 6 ms at 500 Hz under noise of 5e-5 m). Right verdict
// explained by sensor_delay, the delay on xw and none on xb.
TEST(IndependentRig, DelayOnOneChannel) {
  struct C {
    double delay, rate, sigma;
    std::uint64_t seed;
  };
  for (const C c : {C{4e-3, 1000, 2e-5, 4}, C{1e-3, 2000, 1e-5, 5}, C{6e-3, 500, 5e-5, 12}}) {
    Record r;
    r.seed = c.seed;
    r.rate = c.rate;
    r.duration = 3.0;
    r.noise.sigma = c.sigma;
    r.truth.delay_xw = c.delay;
    const auto res = diagnose(r);
    ASSERT_FALSE(res.causes.empty()) << res.summary;
    EXPECT_EQ(res.causes.front().name, "sensor_delay") << names(res);
    EXPECT_EQ(res.verdict, Verdict::Explained) << res.summary;
    const double dw = param(res.causes.front(), "sensor_delay_xw"), db = param(res.causes.front(), "sensor_delay_xb");
    EXPECT_NEAR(dw, c.delay, 0.25 * c.delay) << res.causes.front().evidence;  // excludes 0, the nominal
    EXPECT_LT(db, 0.25 * c.delay) << res.causes.front().evidence;
    // The independence test sees the missing delay: the baseline's wheel
    // residual follows the road outside the 99 % band; the extended model's
    // follows it at fewer lags.
    ASSERT_EQ(res.baseline.size(), res.extended.size());
    for (std::size_t k = 0; k < res.baseline.size(); ++k) {
      if (res.baseline[k].channel != Channel::Xw) continue;
      const auto& before = res.baseline[k].independence.at(0);
      const auto& after = res.extended[k].independence.at(0);
      EXPECT_EQ(before.input, "xr");
      EXPECT_GT(before.outside, 0);
      EXPECT_GT(std::abs(before.peak), before.bound99);
      EXPECT_LT(after.outside, before.outside);
    }
    EXPECT_NE(res.causes.front().evidence.find("xw follows xr"), std::string::npos) << res.causes.front().evidence;
  }
}

// Class 3: both damper sides off nominal (large, near the limit, and the
// other way round: softer in compression, harder in rebound), 500 Hz to 2 kHz.
TEST(IndependentRig, DamperBothSides) {
  struct C {
    double comp, reb, rate, sigma;
    std::uint64_t seed;
  };
  for (const C c : {C{1.8, 0.6, 500, 3e-5, 6}, C{1.3, 0.8, 1000, 1e-5, 7}, C{0.7, 1.5, 2000, 5e-5, 13}}) {
    Record r;
    r.seed = c.seed;
    r.rate = c.rate;
    r.duration = 3.0;
    r.noise.sigma = c.sigma;
    r.truth.damper_comp = c.comp * kBd;
    r.truth.damper_reb = c.reb * kBd;
    const auto res = diagnose(r);
    ASSERT_FALSE(res.causes.empty()) << res.summary;
    EXPECT_EQ(res.causes.front().name, "damper_asymmetry") << names(res);
    EXPECT_EQ(res.verdict, Verdict::Explained) << res.summary;
    EXPECT_EQ(res.causes.size(), 1u) << names(res);
    // Bands of a third of the deviation from nominal: never contain bd.
    const auto& k = res.causes.front();
    EXPECT_NEAR(param(k, "damper_compression_coefficient"), c.comp * kBd, std::abs(c.comp - 1) * kBd / 3) << k.evidence;
    EXPECT_NEAR(param(k, "damper_rebound_coefficient"), c.reb * kBd, std::abs(c.reb - 1) * kBd / 3) << k.evidence;
  }
}

// Class 5: bumps that throw the wheel off the road; the tyre, spring and
// damping alike, exerts nothing while it is in the air.
TEST(IndependentRig, UnilateralTyreWithDamping) {
  for (const auto [bump, seed] : {std::pair{0.03, 8u}, std::pair{0.018, 9u}, std::pair{0.025, 14u}}) {
    Record r;
    r.seed = seed;
    r.rate = seed == 14 ? 500 : 1000;
    r.duration = 4.0;
    r.noise.sigma = 2e-5;
    r.bump = bump;
    r.bump_width = 0.04;
    r.truth.unilateral_tyre = true;
    const auto res = diagnose(r);
    ASSERT_FALSE(res.causes.empty()) << res.summary;
    EXPECT_EQ(res.causes.front().name, "tyre_liftoff") << names(res);
    EXPECT_EQ(res.verdict, Verdict::Explained) << res.summary;
    EXPECT_EQ(res.causes.size(), 1u) << "no parameter change the data do not need: " << names(res);
  }
}

// Class 6 / out of catalogue: a sinusoidal force from outside on the body
// (no candidate has it). Right verdict unexplained, no implausible cause.
TEST(IndependentRig, OutsideForceIsUnexplained) {
  for (const std::uint64_t seed : {10u, 15u, 16u}) {
    Record r;
    r.seed = seed;
    r.rate = seed == 16 ? 2000 : 1000;
    r.duration = 3.0;
    r.noise.sigma = seed == 15 ? 5e-5 : 2e-5;
    r.noise.ar1 = seed == 15 ? 0.5 : 0.0;
    r.truth.shaker = 40.0;
    r.truth.shaker_hz = seed == 10 ? 7.0 : 4.5;
    const auto res = diagnose(r);
    EXPECT_EQ(res.verdict, Verdict::Unexplained) << "seed " << seed << ": " << res.summary;
    for (const auto& c : res.causes)
      for (const auto& p : c.params) EXPECT_TRUE(p.plausible) << c.name << " " << p.name;
  }
}

// A friction law the catalogue does not have (LuGre, bristle dynamics),
// with coloured measurement noise and a slow drift: the cause is body
// friction, named first.
TEST(IndependentRig, LuGreFrictionColouredNoiseAndDrift) {
  struct C {
    double fc, fs, rate, sigma, ar1, drift;
    std::uint64_t seed;
  };
  // Clear (25 / 40 N) with AR(1) noise and a drift; near the limit (8 / 12 N)
  // with white noise at 1e-5 m; clear at 500 Hz with a drift alone.
  for (const C c : {C{25, 40, 1000, 2e-5, 0.6, 2e-5, 11}, C{8, 12, 1000, 1e-5, 0.0, 0.0, 17},
                    C{25, 40, 500, 3e-5, 0.0, 4e-5, 18}}) {
    SCOPED_TRACE(fmt::format("Fc {} N, Fs {} N, {} Hz, seed {}", c.fc, c.fs, c.rate, c.seed));
    Record r;
    r.seed = c.seed;
    r.rate = c.rate;
    r.duration = 4.0;
    r.road_rms = 3e-3;
    r.noise.sigma = c.sigma;
    r.noise.ar1 = c.ar1;
    r.noise.drift = c.drift;
    r.truth.lugre_fc = c.fc;
    r.truth.lugre_fs = c.fs;
    const auto res = diagnose(r);
    ASSERT_FALSE(res.causes.empty()) << res.summary;
    EXPECT_EQ(res.causes.front().name, "body_friction") << names(res);
    EXPECT_NE(res.verdict, Verdict::NothingMissing) << res.summary;
  }
}

// Body friction of the catalogue's kind (Coulomb, a Stribeck peak or none,
// viscous) made another way - a Karnopp stick law in a fixed-step RK4 - on
// a step road (long stuck phases, many stick-slip transitions) and at high
// rate: the fit finds it, and the verdict is explained when the fitted
// effect brings every channel to its floor. Bands exclude 0 (the nominal
// has no friction) and the set's 30 N.
TEST(IndependentRig, KarnoppFrictionOnStepsIsExplained) {
  struct C {
    double fc, fs, rate, sigma, ar1;
    std::uint64_t seed;
  };
  for (const C c : {C{15, 15, 1000, 2e-5, 0, 61}, C{12, 20, 2000, 1e-5, 0, 62}, C{50, 70, 500, 5e-5, 0, 63},
                    C{20, 32, 2000, 2e-5, 0.6, 64}}) {
    SCOPED_TRACE(fmt::format("Fc {} N, Fs {} N, {} Hz, sigma {}, AR(1) {}, seed {}", c.fc, c.fs, c.rate, c.sigma,
                             c.ar1, c.seed));
    Record r;
    r.seed = c.seed;
    r.rate = c.rate;
    r.duration = 6.0;
    r.road_rms = 2e-4;
    r.step = 0.03;
    r.noise.sigma = c.sigma;
    r.noise.ar1 = c.ar1;
    r.truth.karnopp_fc = c.fc;
    r.truth.karnopp_fs = c.fs;
    r.truth.karnopp_vs = 0.01;
    r.truth.karnopp_visc = 20;
    const auto res = diagnose(r);
    ASSERT_FALSE(res.causes.empty()) << res.summary;
    EXPECT_EQ(res.causes.front().name, "body_friction") << names(res);
    EXPECT_EQ(res.verdict, Verdict::Explained) << res.summary;
    EXPECT_EQ(res.causes.size(), 1u) << names(res);
    const auto& k = res.causes.front();
    if (k.params.size() == 4) EXPECT_NEAR(param(k, "coulomb_force"), c.fc, 0.35 * c.fc) << k.evidence;
  }
}

// Class 1, active: open-loop active data with nothing hidden (the class
// that gave `explained`, body_friction at 1 %, on coloured residuals):
// nothing_missing, three seeds, 500 Hz to 2 kHz.
TEST(IndependentActiveRig, NothingHiddenIsNothingMissing) {
  for (const auto [seed, rate] : {std::pair{21u, 500.0}, std::pair{22u, 1000.0}, std::pair{23u, 2000.0}}) {
    ActiveRecord r;
    r.seed = seed;
    r.rate = rate;
    r.sigma = seed == 23 ? 5e-5 : 1e-5;
    const auto res = diagnose_active(r);
    EXPECT_EQ(res.verdict, Verdict::NothingMissing) << "seed " << seed << ": " << res.summary;
    EXPECT_TRUE(res.causes.empty()) << names(res);
  }
}

// Clean active records (open loop, the command held) whose displacement
// transducers' noise is AR(1), 500 Hz to 2 kHz: nothing_missing.
TEST(IndependentActiveRig, ColouredNoiseIsNothingMissing) {
  struct C {
    double rate, sigma, ar1;
    std::uint64_t seed;
  };
  for (const C c : {C{1000, 2e-5, 0.7, 51}, C{500, 5e-5, 0.5, 52}, C{2000, 1e-5, 0.8, 53}}) {
    SCOPED_TRACE(fmt::format("{} Hz, sigma {}, AR(1) {}, seed {}", c.rate, c.sigma, c.ar1, c.seed));
    ActiveRecord r;
    r.seed = c.seed;
    r.rate = c.rate;
    r.sigma = c.sigma;
    r.ar1 = c.ar1;
    const auto res = diagnose_active(r);
    EXPECT_EQ(res.verdict, Verdict::NothingMissing) << res.summary;
    EXPECT_TRUE(res.causes.empty()) << names(res);
    for (const auto& nm : res.noise)
      if (nm.channel == "xb" || nm.channel == "xw") EXPECT_TRUE(nm.sensor.coloured) << nm.channel;
  }
}

// Closed loop: the controller's output, computed from the noisy samples and
// held (zoh), is the command, and the body bearing has Karnopp friction.
// The friction is the one cause: no second effect fits the noise the loop
// feeds back into the command; the verdict is explained.
TEST(IndependentActiveRig, ClosedLoopFrictionIsOneCause) {
  struct C {
    double fc, fs, rate, sigma, gain;
    std::uint64_t seed;
  };
  for (const C c : {C{20, 30, 1000, 2e-5, 40, 71}, C{35, 50, 500, 5e-5, 60, 72}, C{15, 25, 2000, 1e-5, 40, 73}}) {
    SCOPED_TRACE(fmt::format("Fc {} N, Fs {} N, {} Hz, sigma {}, gain {} V/m, seed {}", c.fc, c.fs, c.rate, c.sigma,
                             c.gain, c.seed));
    ActiveRecord r;
    r.seed = c.seed;
    r.rate = c.rate;
    r.sigma = c.sigma;
    r.duration = 4.0;
    r.feedback_gain = c.gain;
    r.friction_fc = c.fc;
    r.friction_fs = c.fs;
    const auto res = diagnose_active(r);
    ASSERT_FALSE(res.causes.empty()) << res.summary;
    EXPECT_EQ(res.causes.front().name, "body_friction") << names(res);
    EXPECT_EQ(res.causes.size(), 1u) << names(res) << "\n" << res.summary;
    // The fitted friction passes the road sensor's noise on through its
    // breakaways: judged against its own floor, the right fit is explained.
    EXPECT_EQ(res.verdict, Verdict::Explained) << res.summary;
  }
}

// Two effects in one active record: an overlapped spool and body friction
// (Karnopp). Both are named - the overlap as itself, not its look-alike the
// voltage dead zone - and nothing else fills the model.
TEST(IndependentActiveRig, OverlapAndFrictionAreBothNamed) {
  struct C {
    double x0, fc, fs, rate, sigma;
    std::uint64_t seed;
  };
  for (const C c : {C{5e-6, 20, 30, 1000, 2e-5, 81}, C{4e-6, 30, 45, 2000, 1e-5, 82}, C{6e-6, 25, 35, 500, 5e-5, 83}}) {
    SCOPED_TRACE(fmt::format("x0 {} m, Fc {} N, Fs {} N, {} Hz, sigma {}, seed {}", c.x0, c.fc, c.fs, c.rate, c.sigma,
                             c.seed));
    ActiveRecord r;
    r.seed = c.seed;
    r.rate = c.rate;
    r.sigma = c.sigma;
    r.duration = 4.0;
    r.overlap = c.x0;
    r.friction_fc = c.fc;
    r.friction_fs = c.fs;
    const auto res = diagnose_active(r);
    std::vector<std::string> got;
    for (const auto& k : res.causes) got.push_back(k.name);
    std::sort(got.begin(), got.end());
    EXPECT_EQ(got, (std::vector<std::string>{"body_friction", "spool_overlap"})) << res.summary;
    for (const auto& k : res.causes)
      if (k.name == "spool_overlap") EXPECT_NEAR(param(k, "spool_overlap"), c.x0, 0.3 * c.x0) << k.evidence;
  }
}

// Class 4: an overlapped spool, clearly (x0 = 5 um, ~20 % of the spool
// travel) and near the limit (0.5 um), three seeds, 1 and 2 kHz: explained
// by spool_overlap, first (not the voltage dead zone valve_deadband); the
// fitted lap within 25 % of the true one (the band excludes 0, the nominal).
TEST(IndependentActiveRig, OverlappedSpool) {
  struct C {
    double x0, rate, sigma;
    std::uint64_t seed;
  };
  for (const C c : {C{5e-6, 1000, 2e-5, 31}, C{5e-6, 2000, 5e-5, 32}, C{0.05e-6, 1000, 1e-5, 33}}) {
    SCOPED_TRACE(fmt::format("x0 {} m, {} Hz, seed {}", c.x0, c.rate, c.seed));
    ActiveRecord r;
    r.seed = c.seed;
    r.rate = c.rate;
    r.sigma = c.sigma;
    r.overlap = c.x0;
    const auto res = diagnose_active(r);
    ASSERT_FALSE(res.causes.empty()) << res.summary;
    EXPECT_EQ(res.causes.front().name, "spool_overlap") << names(res) << "\n" << res.summary;
    EXPECT_EQ(res.verdict, Verdict::Explained) << res.summary;
    EXPECT_NEAR(param(res.causes.front(), "spool_overlap"), c.x0, 0.25 * c.x0) << res.causes.front().evidence;
  }
}

}  // namespace
}  // namespace qcar::diagnose
