// The nonlinear rig against hand-computable cases, invariants, the linear
// models and finite differences.
#include "qcar/plant/rig.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <unsupported/Eigen/MatrixFunctions>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <vector>

#include "qcar/config/load.h"
#include "qcar/plant/friction.h"
#include "qcar/plant/linear_model.h"
#include "qcar/plant/rig_model.h"

namespace qcar::plant {
namespace {

using Fn = std::function<double(double)>;
constexpr double kPi = std::numbers::pi;

/// Drives `rig` from its current time to t_end in steps dt with a road
/// xr(t) (slope vr(t)) and a command held at ua(t) over each step; calls
/// `each` after every step.
void drive(Rig& rig, const Fn& xr, const Fn& vr, const Fn& ua, double t_end, double dt,
           const std::function<void(const Rig&)>& each = {}) {
  double t = rig.state().t;
  while (t < t_end - 1e-12) {
    const double t1 = std::min(t + dt, t_end);
    rig.advance(Hermite{t, t1, xr(t), xr(t1), vr(t), vr(t1)}, Hermite::hold(t, t1, ua(t)));
    t = t1;
    if (each) each(rig);
  }
}
const Fn zero = [](double) { return 0.0; };

config::Params table() { return config::reference_params(); }

TEST(Rig, ModeNames) {
  EXPECT_EQ(mode_from_string("active"), Mode::Active);
  EXPECT_EQ(to_string(Mode::Passive), "passive");
  EXPECT_THROW(mode_from_string("semi"), std::invalid_argument);
}

TEST(Rig, StaticEquilibriumStaysAtRest) {
  for (auto fm : {config::FrictionModel::None, config::FrictionModel::General}) {
    for (auto mode : {Mode::Passive, Mode::Active}) {
      auto p = table();
      p.friction.model = fm;
      Rig rig(p, mode);
      rig.reset(0.0, 0.01);  // road offset: equilibrium moves with it
      drive(rig, [](double) { return 0.01; }, zero, zero, 1.0, 1e-3);
      const auto& s = rig.state();
      EXPECT_NEAR(s.t, 1.0, 1e-15);
      EXPECT_NEAR(s.xb, 0.01, 1e-12) << to_string(mode);
      EXPECT_NEAR(s.xw, 0.01, 1e-12);
      EXPECT_NEAR(s.vb, 0.0, 1e-12);
      EXPECT_NEAR(s.vw, 0.0, 1e-12);
      EXPECT_NEAR(s.ab, 0.0, 1e-9);
      if (mode == Mode::Active) {
        EXPECT_NEAR(s.p1, 0.5 * p.actuator.supply_pressure, 1e-6);
        EXPECT_NEAR(s.p2, 0.5 * p.actuator.supply_pressure, 1e-6);
        EXPECT_NEAR(s.fhyd, 0.0, 1e-9);
      }
      EXPECT_EQ(s.stuck, fm != config::FrictionModel::None);
    }
  }
}

// Huge tyre stiffness (and critical tyre damping): the wheel follows the
// road and the body is a 1-DOF oscillator on ks, bd with a closed-form
// step response  Xb/x0 = 1 - e^{-st}(cos wd t + s/wd sin wd t) + bd/(Mb wd) e^{-st} sin wd t.
TEST(Rig, SingleMassLimitMatchesClosedForm) {
  auto p = table();
  p.passive.tyre_stiffness = 1e9;
  p.passive.tyre_damping = 2.0 * std::sqrt(1e9 * p.passive.wheel_mass);
  Rig rig(p, Mode::Passive);
  const double x0 = 0.02, h = 1e-5;
  // A C1 ramp to x0 over h (a step on the body's time scale), then held.
  rig.advance(Hermite{0.0, h, 0.0, x0, 0.0, 0.0}, Hermite::hold(0.0, h, 0.0));
  const double Mb = p.passive.body_mass, ks = p.passive.spring_stiffness,
               bd = p.passive.damper_coefficient;
  const double w = std::sqrt(ks / Mb), sg = bd / (2 * Mb), wd = std::sqrt(w * w - sg * sg);
  double worst = 0;
  drive(rig, [&](double) { return x0; }, zero, zero, 3.0, 1e-3, [&](const Rig& r) {
    const double t = r.state().t;
    const double e = std::exp(-sg * t);
    const double xb = x0 * (1 - e * (std::cos(wd * t) + sg / wd * std::sin(wd * t)) +
                            bd / (Mb * wd) * e * std::sin(wd * t));
    worst = std::max(worst, std::abs(r.state().xb - xb));
    if (t > 0.01) {
      EXPECT_NEAR(r.state().xw, x0, 1e-4 * x0);
    }
  });
  EXPECT_LT(worst, 2e-3 * x0);
}

// With the road at rest the passive rig's energy can only decrease, at the
// rate of the damper and tyre dissipation.
TEST(Rig, PassiveEnergyDecaysByDissipation) {
  auto p = table();
  Rig rig(p, Mode::Passive);
  const double x0 = 0.03, h = 0.01;
  rig.advance(Hermite{0.0, h, 0.0, x0, 0.0, 0.0}, Hermite::hold(0.0, h, 0.0));
  const auto& ps = p.passive;
  auto energy = [&](const State& s) {
    return 0.5 * ps.body_mass * s.vb * s.vb + 0.5 * ps.wheel_mass * s.vw * s.vw +
           0.5 * ps.spring_stiffness * std::pow(s.xw - s.xb, 2) +
           0.5 * ps.tyre_stiffness * std::pow(s.xr - s.xw, 2);
  };
  auto power = [&](const State& s) {
    return ps.damper_coefficient * std::pow(s.vw - s.vb, 2) + ps.tyre_damping * s.vw * s.vw;
  };
  const double E0 = energy(rig.state());
  ASSERT_GT(E0, 0.1);
  double E_prev = E0, P_prev = power(rig.state()), dissipated = 0;
  drive(rig, [&](double) { return x0; }, zero, zero, h + 2.0, 1e-4, [&](const Rig& r) {
    const double E = energy(r.state()), P = power(r.state());
    EXPECT_LE(E, E_prev + 1e-9 * E0);
    dissipated += 0.5 * (P + P_prev) * 1e-4;  // trapezoid
    E_prev = E;
    P_prev = P;
  });
  EXPECT_LT(E_prev, 0.01 * E0);
  EXPECT_NEAR(E0 - E_prev, dissipated, 2e-3 * E0);
}

// Eqs. 16-17: the orifice flows of a spool displaced by +xs at (P1, P2)
// mirror those of -xs at (P2, P1), and equal the hand-computed values.
TEST(RigModel, ValveFlowSymmetry) {
  const auto p = table();
  RigModel m(p, Mode::Active);
  const double Psa = p.actuator.supply_pressure, Kfa = p.servovalve.flow_constant;
  const double k = p.actuator.chamber_volume / p.actuator.bulk_modulus, Ria = p.actuator.leakage_resistance;
  RigInputs in{Hermite::hold(0, 1, 0), Hermite::hold(0, 1, 0), {}};
  auto flows = [&](double xs, double P1, double P2) {
    double y[7] = {xs, P1, P2, 0, 0, 0, 0}, f[7];
    m.rhs(0.0, y, in, Phase{}, f);
    const double leak = (P1 - P2) / Ria;
    return std::pair{k * f[1] + leak, leak - k * f[2]};  // eqs. 21-22 with Xb' = Xw' = 0
  };
  const double xs = 1e-5;
  for (double dp : {0.0, 2e6, -3e6}) {
    const double P1 = 0.5 * Psa + dp, P2 = 0.5 * Psa - dp;
    auto [q1p, q2p] = flows(xs, P1, P2);
    auto [q1m, q2m] = flows(-xs, P2, P1);
    EXPECT_NEAR(q1p, Kfa * xs * std::sqrt(Psa - P1), 1e-15);
    EXPECT_NEAR(q2p, Kfa * xs * std::sqrt(P2), 1e-15);
    EXPECT_NEAR(q1m, -Kfa * xs * std::sqrt(P2), 1e-15);
    EXPECT_NEAR(q2m, -Kfa * xs * std::sqrt(Psa - P1), 1e-15);
    EXPECT_NEAR(q1p, -q2m, 1e-15);
    EXPECT_NEAR(q2p, -q1m, 1e-15);
  }
  // Overshoot above supply: backflow through the orifice (convention 5), finite.
  auto [q1, q2] = flows(xs, Psa + 1e5, 0.5 * Psa);
  EXPECT_NEAR(q1, -Kfa * xs * std::sqrt(1e5), 1e-15);
  EXPECT_GT(q2, 0.0);
}

// The passive rig is linear without friction: its free response over each
// step is exp(A h) of the linear model (modes: frequencies and damping),
// and its body mode near 1.7 Hz shows in the zero crossings.
TEST(Rig, PassiveModesMatchLinearModel) {
  const auto p = table();
  const auto lin = passive_linear_model(p);
  Rig rig(p, Mode::Passive);
  const double x0 = 0.02;
  rig.advance(Hermite{0.0, 0.02, 0.0, x0, 0.0, 0.0}, Hermite::hold(0.0, 0.02, 0.0));
  auto deviation = [&](const State& s) {  // x - x_static for a road at x0
    return Eigen::Vector4d(s.xb - x0, s.vb, s.xw - x0, s.vw);
  };
  const double h = 1e-3;
  const Eigen::Matrix4d Phi = (lin.A * h).exp();
  Eigen::Vector4d x = deviation(rig.state());
  const double scale = x.cwiseAbs().maxCoeff();
  double worst = 0, t_last_cross = -1, periods = 0, t_first = -1;
  double prev_xb = rig.state().xb - x0;
  drive(rig, [&](double) { return x0; }, zero, zero, 3.0, h, [&](const Rig& r) {
    x = Phi * x;
    const Eigen::Vector4d xs = deviation(r.state());
    worst = std::max(worst, (xs - x).cwiseQuotient(Eigen::Vector4d(1, 10, 1, 10)).cwiseAbs().maxCoeff());
    x = xs;
    const double xb = r.state().xb - x0;
    if (prev_xb < 0 && xb >= 0 && r.state().t > 0.1) {  // upward zero crossings
      if (t_first < 0) t_first = r.state().t; else periods += 1;
      t_last_cross = r.state().t;
    }
    prev_xb = xb;
  });
  EXPECT_LT(worst, 1e-5 * scale);
  // Body mode from eig(A).
  const Eigen::Vector4cd ev = lin.A.eigenvalues();
  double wd_body = 1e9;
  for (int i = 0; i < 4; ++i)
    if (ev(i).imag() > 0) wd_body = std::min(wd_body, ev(i).imag());
  ASSERT_GE(periods, 3);
  const double f_meas = periods / (t_last_cross - t_first);
  EXPECT_NEAR(f_meas, wd_body / (2 * kPi), 0.02 * wd_body / (2 * kPi));
  EXPECT_NEAR(f_meas, 1.7, 0.15);
}

// A small open-loop ua step: Fhyd and Xb follow eq. 35 with the spool lag
// of eq. 15 (z' = (ea - z)/tau_a, Fhyd' = ... + B[3] z).
TEST(Rig, ActiveSmallSignalMatchesLinearModel) {
  const auto p = table();
  const auto lin = active_linear_model(p);
  Eigen::Matrix<double, 6, 6> Aa = Eigen::Matrix<double, 6, 6>::Zero();
  Aa.topLeftCorner<5, 5>() = lin.A;
  Aa.block<5, 1>(0, 5) = lin.B;
  const double tau = p.servovalve.time_constant;
  Aa(5, 5) = -1.0 / tau;
  Eigen::Matrix<double, 6, 1> Ba = Eigen::Matrix<double, 6, 1>::Zero();
  Ba(5) = 1.0 / tau;
  // Exact step propagation via the augmented exponential.
  const double h = 1e-3, ea = 0.02;
  Eigen::Matrix<double, 7, 7> M = Eigen::Matrix<double, 7, 7>::Zero();
  M.topLeftCorner<6, 6>() = Aa * h;
  M.block<6, 1>(0, 6) = Ba * ea * h;
  const Eigen::Matrix<double, 7, 7> E = M.exp();
  Eigen::Matrix<double, 7, 1> z = Eigen::Matrix<double, 7, 1>::Zero();
  z(6) = 1.0;

  Rig rig(p, Mode::Active);
  double worst_f = 0, worst_x = 0, max_f = 0, max_x = 0;
  drive(rig, zero, zero, [&](double) { return ea; }, 0.5, h, [&](const Rig& r) {
    z = E * z;
    const double fhyd_lin = z(2), xb_lin = z(3) + z(4);  // Xb = (Xb - Xw) + (Xw - Xr)
    worst_f = std::max(worst_f, std::abs(r.state().fhyd - fhyd_lin));
    worst_x = std::max(worst_x, std::abs(r.state().xb - xb_lin));
    max_f = std::max(max_f, std::abs(fhyd_lin));
    max_x = std::max(max_x, std::abs(xb_lin));
  });
  ASSERT_GT(max_x, 1e-4);
  EXPECT_LT(worst_f, 1e-2 * max_f);
  EXPECT_LT(worst_x, 1e-2 * max_x);
  EXPECT_NEAR(rig.state().ua, ea, 1e-15);
}

// Eqs. 9-10 and the Stribeck form as pure functions.
TEST(Friction, PureFunctions) {
  auto f = table().friction;
  f.model = config::FrictionModel::Simple;
  const double v = 0.01;
  EXPECT_NEAR(friction::slipping(f, 1, v, 40.0, 5.0, 0.5),
              30.0 * std::exp(v / -0.015) + 40.0 * v, 1e-12);
  EXPECT_NEAR(friction::slipping(f, -1, -v, 40.0, 5.0, 0.5),
              -30.0 * std::exp(v / -0.015) - 40.0 * v, 1e-12);
  f.model = config::FrictionModel::General;
  EXPECT_NEAR(friction::slipping(f, 1, v, 40.0, 5.0, 0.5),
              30.0 * std::exp(v / -0.015) + 0.05 * 40.0 * 5.0 / 0.5 + 40.0 * v, 1e-12);
  f.model = config::FrictionModel::Stribeck;
  f.coulomb_force = 20.0;
  f.static_force = 45.0;
  f.stribeck_speed = 0.01;
  EXPECT_NEAR(friction::slipping(f, 1, 0.0, 40.0, 5.0, 0.5), 45.0, 1e-12);
  EXPECT_NEAR(friction::slipping(f, -1, -1.0, 40.0, 5.0, 0.5), -20.0 - 40.0, 1e-9);
  EXPECT_NEAR(friction::applied_force(f, 100.0, 0.0, 0.1), 100.0 + f.stiction_damping * 0.1, 1e-12);
  EXPECT_TRUE(friction::holds(f, -45.0));
  EXPECT_FALSE(friction::holds(f, 45.1));
  f.model = config::FrictionModel::None;
  EXPECT_EQ(friction::slipping(f, 1, v, 40.0, 5.0, 0.5), 0.0);
}

// A slowly varying suspension force: the body sticks, breaks away when the
// applied force passes the breakaway force, slides and sticks again - each
// transition one located event, no chattering.
TEST(Rig, FrictionStickSlipWithoutChattering) {
  for (auto fm : {config::FrictionModel::Simple, config::FrictionModel::General,
                  config::FrictionModel::Stribeck}) {
    auto p = table();
    p.friction.model = fm;
    Rig rig(p, Mode::Passive);
    const double A = 0.01, w = 2 * kPi * 0.25;
    std::vector<int> stuck;
    double xb_stuck = 0, worst_hold = 0, max_stuck_force = 0, worst_excess = -1e300;
    bool was_stuck = true;
    drive(rig, [&](double t) { return A * std::sin(w * t); },
          [&](double t) { return A * w * std::cos(w * t); }, zero, 8.0, 1e-3, [&](const Rig& r) {
            const auto& s = r.state();
            stuck.push_back(s.stuck);
            if (s.stuck) {
              EXPECT_EQ(s.vb, 0.0);
              EXPECT_EQ(s.ab, 0.0);
              if (was_stuck) worst_hold = std::max(worst_hold, std::abs(s.xb - xb_stuck));
              xb_stuck = s.xb;
              // The bearing holds up to breakaway, and beyond it as long as
              // no slip direction is consistent (Stribeck static force or
              // eq. 9's Coulomb term above the force on the body).
              const double ta = std::tan(p.passive.passive_unit_angle * kPi / 180);
              const double up = s.fsusp - friction::slipping(p.friction, 1, 0.0, p.passive.wheel_mass, s.aw, ta);
              const double down = s.fsusp - friction::slipping(p.friction, -1, 0.0, p.passive.wheel_mass, s.aw, ta);
              if (up > 1e-6 || down < -1e-6)
                worst_excess = std::max(worst_excess, std::abs(s.ffric) - p.friction.breakaway_force);
              max_stuck_force = std::max(max_stuck_force, std::abs(s.ffric));
            }
            was_stuck = s.stuck;
          });
    int transitions = 0, shortest = 1 << 30, run = 1;
    for (size_t i = 1; i < stuck.size(); ++i) {
      if (stuck[i] != stuck[i - 1]) {
        if (std::getenv("QCAR_TEST_VERBOSE")) std::printf("%s phase %d ms\n", stuck[i - 1] ? "stuck" : "slip", run);
        ++transitions;
        shortest = std::min(shortest, run);
        run = 1;
      } else {
        ++run;
      }
    }
    const auto st = rig.stats();
    EXPECT_GE(transitions, 4) << config::to_string(fm);
    EXPECT_LE(transitions, 40) << config::to_string(fm);
    EXPECT_GE(shortest, 20) << "phases shorter than 20 ms: chattering, " << config::to_string(fm);
    EXPECT_GE(st.root_events, transitions);
    EXPECT_LE(st.root_events, 2 * transitions + 4);
    EXPECT_LT(worst_hold, 1e-15);  // Xb' = 0: only Newton round-off
    EXPECT_LE(worst_excess, 1e-6) << config::to_string(fm);
    EXPECT_GT(max_stuck_force, 0.5 * p.friction.breakaway_force);
  }
}

// A rough road under eq. 9, whose Coulomb term mu Mw Xw''/tan(alpha) can
// exceed the breakaway force: breakaway only into a consistent slip, so the
// events stay few (no storm of zero-length phases).
TEST(Rig, GeneralFrictionOnRoughRoadHasNoEventStorm) {
  auto p = table();
  p.friction.model = config::FrictionModel::General;
  Rig rig(p, Mode::Active);
  const Fn xr = [](double t) {
    double x = 0;
    for (int k = 1; k <= 40; ++k) x += 2e-3 / k * std::sin(2 * kPi * 1.7 * k * t + 0.3 * k * k);
    return x;
  };
  const Fn vr = [](double t) {
    double v = 0;
    for (int k = 1; k <= 40; ++k) v += 2e-3 / k * 2 * kPi * 1.7 * k * std::cos(2 * kPi * 1.7 * k * t + 0.3 * k * k);
    return v;
  };
  long toggles = 0;
  bool last = true;
  drive(rig, xr, vr, zero, 3.0, 1e-3, [&](const Rig& r) {
    toggles += r.state().stuck != last;
    last = r.state().stuck;
  });
  const auto st = rig.stats();
  EXPECT_GT(st.root_events, 5);
  EXPECT_LT(st.root_events, 300);
  EXPECT_LE(toggles, st.root_events);
}

// The exact (forward-differentiated) Jacobian against central differences,
// away from the switching points, with every option that adds a term.
TEST(RigModel, JacobianMatchesFiniteDifferences) {
  for (auto mode : {Mode::Passive, Mode::Active}) {
    for (bool stuck : {false, true}) {
      auto p = table();
      p.friction.model = config::FrictionModel::General;
      p.model.delta_alpha_geometry = true;
      p.model.cos_on_viscous = true;
      p.model.cos_on_volume_rate = true;
      p.effects.actuator_coulomb = 15.0;
      p.effects.actuator_coulomb_velocity = 0.05;
      p.effects.spring_cubic = 1e6;
      p.effects.damper_compression_coefficient = 500.0;
      RigModel m(p, mode);
      const int n = m.size();
      std::vector<double> y = m.equilibrium(0.01);
      const int b = m.body_index();
      y[b + 0] += 0.004;
      y[b + 1] = stuck ? 0.0 : 0.03;
      y[b + 2] -= 0.002;
      y[b + 3] += 0.05;
      if (mode == Mode::Active) {
        y[0] = 3e-6;
        y[1] += 1.5e6;
        y[2] -= 0.7e6;
      }
      const RigInputs in{Hermite{0, 0.01, 0.01, 0.012, 0.1, 0.3}, Hermite::hold(0, 0.01, 0.4), {}};
      Phase ph;
      ph.stuck = stuck;
      std::vector<double> J(n * n), f1(n), f2(n);
      m.jacobian(0.004, y.data(), in, ph, J.data());
      const auto scale = m.abs_tolerances();
      for (int c = 0; c < n; ++c) {
        const double hc = 1e-6 * std::max(std::abs(y[c]), scale[c] * 1e3);
        auto yp = y, ym = y;
        yp[c] += hc;
        ym[c] -= hc;
        m.rhs(0.004, yp.data(), in, ph, f1.data());
        m.rhs(0.004, ym.data(), in, ph, f2.data());
        for (int r = 0; r < n; ++r) {
          const double fd = (f1[r] - f2[r]) / (2 * hc);
          const double ex = J[c * n + r];
          EXPECT_NEAR(ex, fd, 1e-5 * std::abs(fd) + 1e-9 * (std::abs(ex) + 1.0))
              << to_string(mode) << (stuck ? " stuck" : " slipping") << " d f" << r << "/d y" << c;
        }
      }
    }
  }
}

// Each model option and effect term against its formula, at one state.
TEST(RigModel, OptionAndEffectTermsMatchFormulas) {
  const auto base = table();
  const double d = 0.004, vb = 0.02, vw = -0.03, dP = 2e6;
  auto active_rates = [&](const config::Params& p) {
    RigModel m(p, Mode::Active);
    auto y = m.equilibrium(0.0);
    y[1] += dP;
    y[3] = d;  // Xb - Xw = d
    y[4] = vb;
    y[6] = p.passive.wheel_mass * vw;  // pw with Xr = 0
    std::vector<double> f(7);
    m.rhs(0.0, y.data(), RigInputs{Hermite::hold(0, 1, 0), Hermite::hold(0, 1, 0), {}}, Phase{}, f.data());
    return f;
  };
  const double Mb = base.passive.body_mass, Ac = base.actuator.area, Bva = base.actuator.viscous_damping;
  const double a = base.actuator.angle * kPi / 180, fhyd = Ac * dP, rel = vb - vw;
  {  // nominal: eq. 24 with cos on Fhyd only
    const auto f = active_rates(base);
    EXPECT_NEAR(f[4], (fhyd * std::cos(a) - Bva * rel) / Mb, 1e-12);
    // eq. 21 at xs = 0: (V/be) P1' = -Ac (Xb' - Xw') - (P1 - P2)/Ria
    EXPECT_NEAR(f[1], base.actuator.bulk_modulus / base.actuator.chamber_volume *
                          (-Ac * rel - dP / base.actuator.leakage_resistance), 1e-6);
  }
  {  // delta-alpha from the linkage geometry
    auto p = base;
    p.model.delta_alpha_geometry = true;
    const double L = p.model.linkage_length;
    const double a2 = std::atan(L * std::sin(a) / (L * std::cos(a) + d));
    EXPECT_LT(a2, a);  // extension steepens the actuator
    EXPECT_NEAR(active_rates(p)[4], (fhyd * std::cos(a2) - Bva * rel) / Mb, 1e-12);
  }
  {  // eq. 24 as printed, and the volume rate through cos(alpha)
    auto p = base;
    p.model.cos_on_viscous = true;
    p.model.cos_on_volume_rate = true;
    const auto f = active_rates(p);
    EXPECT_NEAR(f[4], (fhyd - Bva * rel) * std::cos(a) / Mb, 1e-12);
    EXPECT_NEAR(f[1], p.actuator.bulk_modulus / p.actuator.chamber_volume *
                          (-Ac * std::cos(a) * rel - dP / p.actuator.leakage_resistance), 1e-6);
  }
  {  // actuator Coulomb friction, smooth sign
    auto p = base;
    p.effects.actuator_coulomb = 20.0;
    p.effects.actuator_coulomb_velocity = 0.01;
    EXPECT_NEAR(active_rates(p)[4],
                (fhyd * std::cos(a) - Bva * rel - 20.0 * std::tanh(rel / 0.01)) / Mb, 1e-12);
  }
  {  // add_tyre_mass: the wheel momentum is (Mw + Mr) Xw'
    auto p = base;
    p.model.add_tyre_mass = true;
    RigModel m(p, Mode::Passive);
    const double Mw = p.passive.wheel_mass + p.passive.tyre_mass;
    double y[4] = {0, 0, 0, Mw * vw}, f[4];
    m.rhs(0.0, y, RigInputs{Hermite::hold(0, 1, 0), Hermite::hold(0, 1, 0), {}}, Phase{}, f);
    EXPECT_NEAR(f[2], vw, 1e-15);
  }
  auto passive_accel = [&](const config::Params& p, double dv) {
    RigModel m(p, Mode::Passive);
    // Xw - Xb = d, Xw' - Xb' = dv with Xb' = 0.
    double y[4] = {0.0, 0.0, d, p.passive.wheel_mass * dv}, f[4];
    m.rhs(0.0, y, RigInputs{Hermite::hold(0, 1, 0), Hermite::hold(0, 1, 0), {}}, Phase{}, f);
    return f[1];
  };
  const double ks = base.passive.spring_stiffness, bd = base.passive.damper_coefficient;
  EXPECT_NEAR(passive_accel(base, 0.1), (ks * d + bd * 0.1) / Mb, 1e-12);  // eq. 7
  {
    auto p = base;
    p.model.passive_unit_angle_applied = true;
    const double c = std::pow(std::cos(p.passive.passive_unit_angle * kPi / 180), 2);
    EXPECT_NEAR(passive_accel(p, 0.1), c * (ks * d + bd * 0.1) / Mb, 1e-12);
  }
  {
    auto p = base;
    p.effects.damper_compression_coefficient = 700.0;
    p.effects.spring_cubic = 3e7;
    EXPECT_NEAR(passive_accel(p, 0.1), (ks * d + 3e7 * d * d * d + 700.0 * 0.1) / Mb, 1e-12);
    EXPECT_NEAR(passive_accel(p, -0.1), (ks * d + 3e7 * d * d * d - bd * 0.1) / Mb, 1e-12);
  }
}

TEST(Rig, IntegratorFailureBecomesClearError) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const char* method : {"erk", "bdf", "adams"}) {
    auto p = table();
    p.simulation.method = method;
    Rig rig(p, Mode::Active);
    drive(rig, zero, zero, zero, 0.01, 1e-3);
    try {
      rig.advance(Hermite::hold(0.01, 0.011, 0.0), Hermite::hold(0.01, 0.011, nan));
      FAIL() << "NaN command integrated by " << method;
    } catch (const std::runtime_error& e) {
      // The call, the SUNDIALS flag, and where.
      const std::string msg = e.what();
      EXPECT_NE(msg.find("Rig::advance(active)"), std::string::npos) << msg;
      EXPECT_NE(msg.find("RHSFUNC"), std::string::npos) << msg;  // CV_/ARK_ flag names
      EXPECT_NE(msg.find("t = 0.01 s"), std::string::npos) << msg;
    }
  }
  Rig passive(table(), Mode::Passive);
  EXPECT_THROW(passive.advance(Hermite::hold(0.0, 0.001, nan), Hermite{}), std::runtime_error);
  EXPECT_THROW(passive.advance(Hermite::hold(0.0, 0.0, 0.0), Hermite{}), std::invalid_argument);
}

TEST(Rig, DeterministicAndResettable) {
  auto p = table();
  p.friction.model = config::FrictionModel::General;
  auto run = [&](Rig& rig) {
    rig.reset(0.0, 0.0);
    drive(rig, [](double t) { return 0.02 * std::sin(9.0 * t) * std::sin(1.3 * t); },
          [](double t) { return 0.02 * (9.0 * std::cos(9.0 * t) * std::sin(1.3 * t) +
                                        1.3 * std::sin(9.0 * t) * std::cos(1.3 * t)); },
          [](double t) { return 0.5 * std::sin(3.0 * t); }, 1.0, 1e-3);
    return rig.state();
  };
  Rig a(p, Mode::Active), b(p, Mode::Active);
  const State s1 = run(a), s2 = run(b), s3 = run(a);
  for (const State* s : {&s2, &s3}) {
    EXPECT_EQ(s1.xb, s->xb);
    EXPECT_EQ(s1.vw, s->vw);
    EXPECT_EQ(s1.p1, s->p1);
    EXPECT_EQ(s1.ffric, s->ffric);
  }
}

TEST(Rig, VoltageLimitAndDeadband) {
  auto p = table();
  p.effects.valve_deadband = 0.3;
  Rig rig(p, Mode::Active);
  drive(rig, zero, zero, [](double) { return 0.25; }, 0.05, 1e-3);
  EXPECT_EQ(rig.state().xs, 0.0);  // inside the deadband: the spool does not move
  EXPECT_NEAR(rig.state().ua, 0.25, 1e-15);
  drive(rig, zero, zero, [](double) { return 50.0; }, 0.1, 1e-3);
  EXPECT_NEAR(rig.state().ua, p.servovalve.voltage_limit, 1e-15);
  // Spool tends to ka (ulim - deadband).
  EXPECT_NEAR(rig.state().xs, p.servovalve.spool_gain * (p.servovalve.voltage_limit - 0.3),
              1e-5 * p.servovalve.spool_gain);
}

TEST(Rig, SensorDelayAndGain) {
  auto p = table();
  p.effects.sensor_delay = 0.0125;
  p.effects.sensor_gain = {1.0, 1.1, 0.9};
  Rig rig(p, Mode::Passive), ref(table(), Mode::Passive);
  const Fn xr = [](double t) { return 0.01 * std::sin(5.0 * t); };
  const Fn vr = [](double t) { return 0.05 * std::cos(5.0 * t); };
  std::vector<State> truth;
  drive(ref, xr, vr, zero, 0.5, 1e-3, [&](const Rig& r) { truth.push_back(r.state()); });
  drive(rig, xr, vr, zero, 0.5, 1e-3);
  const auto m = rig.sensors();
  // t - d = 0.4875 s lies between samples 486 (0.487 s) and 487 (0.488 s).
  EXPECT_NEAR(m.xr, xr(0.5 - 0.0125), 1e-9);
  const double xb_d = 0.5 * (truth[486].xb + truth[487].xb);
  EXPECT_NEAR(m.xb, 1.1 * xb_d, 1e-7);
  EXPECT_NEAR(m.vb, rig.state().vb, 1e-15);  // velocities are not delayed
  EXPECT_NEAR(ref.sensors().xb, ref.state().xb, 0.0);
}

TEST(Rig, TyreLiftoffLimitsTyrePull) {
  // A road dropping away faster than the wheel can follow.
  const Fn xr = [](double t) { return -0.1 * std::min(t / 0.02, 1.0); };
  const Fn vr = [](double t) { return t < 0.02 ? -5.0 : 0.0; };
  for (bool liftoff : {false, true}) {
    auto p = table();
    p.effects.tyre_liftoff = liftoff;
    Rig rig(p, Mode::Passive);
    const double lim = (p.passive.body_mass + p.passive.wheel_mass) * p.model.gravity;
    double min_ft = 0;
    drive(rig, xr, vr, zero, 0.02, 1e-3, [&](const Rig& r) {
      const auto& s = r.state();
      // Tyre spring force from the wheel equation: Mw Xw'' = -Fsusp + Ft + bt (Xr' - Xw').
      const double ft = p.passive.wheel_mass * s.aw + s.fsusp - p.passive.tyre_damping * (vr(s.t) - s.vw);
      min_ft = std::min(min_ft, ft);
    });
    if (liftoff)
      EXPECT_NEAR(min_ft, -lim, 1e-6 * lim);
    else
      EXPECT_LT(min_ft, -2 * lim);
  }
}

}  // namespace
}  // namespace qcar::plant

namespace qcar::plant {
namespace {

// The linear passive rig's exact discrete-time solution (exact_linear.h)
// against CVODE at tight tolerances, on a road with steps in value and
// slope between the intervals' Hermite pieces and uneven interval lengths.
TEST(Rig, ExactLinearSolutionMatchesTightCvode) {
  auto p = table();
  ASSERT_TRUE(p.simulation.exact_linear);
  auto q = p;
  q.simulation.exact_linear = false;
  q.simulation.rtol = 1e-11;
  q.simulation.atol_position = 1e-14;
  Rig exact(p, Mode::Passive), cvode(q, Mode::Passive);
  const Fn xr = [](double t) { return 0.03 * std::sin(11.0 * t) + (t > 0.2 ? 0.02 : 0.0); };
  const Fn vr = [](double t) { return 0.33 * std::cos(11.0 * t); };
  double worst = 0, peak = 0;
  double t = 0;
  for (int k = 0; t < 1.0; ++k) {
    const double t1 = t + (k % 3 == 0 ? 1e-3 : 2.5e-3);
    const Hermite road{t, t1, xr(t), xr(t1), vr(t), vr(t1)};
    exact.advance(road, Hermite{});
    cvode.advance(road, Hermite{});
    worst = std::max({worst, std::abs(exact.state().xb - cvode.state().xb),
                      std::abs(exact.state().xw - cvode.state().xw)});
    peak = std::max(peak, std::abs(exact.state().xw));
    t = t1;
  }
  EXPECT_GT(peak, 0.01);
  EXPECT_LT(worst, 1e-9) << "exact vs CVODE rtol 1e-11";
  EXPECT_EQ(exact.stats().rhs_evals, 0);  // no integrator involved
  EXPECT_GT(cvode.stats().rhs_evals, 0);
}

// A held command: eq. 15 solved exactly (Spool) gives what CVODE gives
// integrating eq. 15 with the command as an input (restarted at each jump).
TEST(Rig, HeldCommandSpoolMatchesIntegratedSpool) {
  auto p = table();
  p.friction.model = config::FrictionModel::General;
  p.simulation.rtol = 1e-10;
  p.simulation.atol_position = 1e-13;
  Rig held(p, Mode::Active), integrated(p, Mode::Active);
  double worst_x = 0, worst_xs = 0, peak_xs = 0;
  for (int k = 0; k < 600; ++k) {
    const double t = k * 1e-3, t1 = (k + 1) * 1e-3;
    const double ua = 0.8 * std::sin(7.0 * t) + (k % 50 < 25 ? 0.3 : -0.3);
    const Hermite road{t, t1, 0.0, 0.0, 0.0, 0.0};
    held.advance(road, Hermite::hold(t, t1, ua));
    // The same constant, but not marked as a hold (a smooth input whose
    // slopes are 1e-300 V/s): the rig integrates eq. 15.
    integrated.advance(road, Hermite{t, t1, ua, ua, 1e-300, 1e-300});
    worst_x = std::max({worst_x, std::abs(held.state().xb - integrated.state().xb),
                        std::abs(held.state().xw - integrated.state().xw)});
    worst_xs = std::max(worst_xs, std::abs(held.state().xs - integrated.state().xs));
    peak_xs = std::max(peak_xs, std::abs(held.state().xs));
  }
  EXPECT_GT(peak_xs, 1e-5);
  EXPECT_LT(worst_xs, 1e-9 * peak_xs / 1e-5);
  EXPECT_LT(worst_x, 1e-8);
  EXPECT_LT(held.stats().restarts, integrated.stats().restarts);
}

}  // namespace
}  // namespace qcar::plant
