// LQR designed on the sampled linear model of eq. 35 (see lqr.h).
#include "qcar/controller/lqr.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>
#include <unsupported/Eigen/MatrixFunctions>

#include "qcar/sdk/law.hpp"

namespace qcar::controller {

using M5 = Eigen::Matrix<double, 5, 5>;
using V5 = Eigen::Matrix<double, 5, 1>;

std::pair<M5, V5> discretize_zoh(const M5& A, const V5& B, double h) {
  if (!(h > 0) || !std::isfinite(h)) throw std::invalid_argument(fmt::format("discretize_zoh: period {} s must be > 0", h));
  Eigen::Matrix<double, 6, 6> M = Eigen::Matrix<double, 6, 6>::Zero();
  M.topLeftCorner<5, 5>() = A * h;
  M.topRightCorner<5, 1>() = B * h;
  const Eigen::Matrix<double, 6, 6> E = M.exp();
  return {E.topLeftCorner<5, 5>(), E.topRightCorner<5, 1>()};
}

LqrDesign design_lqr(const M5& A, const V5& B, double h, const LqrWeights& w) {
  for (double q : w.q)
    if (!(q >= 0) || !std::isfinite(q)) throw std::invalid_argument("design_lqr: the q weights must be finite and >= 0");
  if (!(w.r > 0) || !std::isfinite(w.r)) throw std::invalid_argument("design_lqr: r must be finite and > 0");
  LqrDesign d;
  std::tie(d.Ad, d.Bd) = discretize_zoh(A, B, h);
  M5 Q = M5::Zero();
  for (int i = 0; i < 5; ++i) Q(i, i) = w.q[i];
  // Structured doubling (lqr.h).
  M5 Ak = d.Ad, Gk = d.Bd * d.Bd.transpose() / w.r, Hk = Q;
  const M5 I = M5::Identity();
  bool converged = false;
  for (d.iterations = 1; d.iterations <= 100; ++d.iterations) {
    const Eigen::PartialPivLU<M5> W(I + Gk * Hk);
    const M5 WiA = W.solve(Ak), WiG = W.solve(Gk);
    const M5 H1 = Hk + Ak.transpose() * Hk * WiA;
    const M5 G1 = Gk + Ak * WiG * Ak.transpose();
    const M5 A1 = Ak * WiA;
    const double change = (H1 - Hk).norm();
    Hk = 0.5 * (H1 + H1.transpose());
    Gk = 0.5 * (G1 + G1.transpose());
    Ak = A1;
    if (!Hk.allFinite()) break;
    if (change <= 1e-14 * Hk.norm()) {
      converged = true;
      break;
    }
  }
  if (!converged) throw std::runtime_error("design_lqr: the doubling iteration for the DARE did not converge");
  d.X = Hk;
  const double s = w.r + (d.Bd.transpose() * d.X * d.Bd)(0, 0);
  const Eigen::Matrix<double, 1, 5> K = (d.Bd.transpose() * d.X * d.Ad) / s;
  for (int i = 0; i < 5; ++i) d.K[i] = K(i);
  const M5 res = d.Ad.transpose() * d.X * d.Ad -
                 d.Ad.transpose() * d.X * d.Bd * (d.Bd.transpose() * d.X * d.Ad) / s + Q - d.X;
  d.residual = res.norm() / d.X.norm();
  const Eigen::EigenSolver<M5> es(d.Ad - d.Bd * K);
  for (int i = 0; i < 5; ++i) {
    d.closed_loop_poles[i] = es.eigenvalues()(i);
    if (!(std::abs(d.closed_loop_poles[i]) < 1.0))
      throw std::runtime_error(fmt::format("design_lqr: closed-loop pole |z| = {} is not inside the unit circle",
                                           std::abs(d.closed_loop_poles[i])));
  }
  return d;
}

LqrWeights lqr_weights(const LawSetup& setup) {
  const sdk::Config cfg(setup.init());
  cfg.check_known({"q_vb", "q_vw", "q_fhyd", "q_susp", "q_tyre", "r"});
  LqrWeights w;
  const char* keys[5] = {"q_vb", "q_vw", "q_fhyd", "q_susp", "q_tyre"};
  for (int i = 0; i < 5; ++i) w.q[i] = cfg.get(keys[i], w.q[i]);
  w.r = cfg.get("r", w.r);
  for (int i = 0; i < 5; ++i)
    if (!(w.q[i] >= 0))
      throw std::invalid_argument(fmt::format("law config {}: key '{}': {} must be >= 0", setup.config_path(), keys[i], w.q[i]));
  if (!(w.r > 0))
    throw std::invalid_argument(fmt::format("law config {}: key 'r': {} must be > 0", setup.config_path(), w.r));
  return w;
}

LqrDesign design_lqr(const LawSetup& setup) {
  const auto& in = setup.init();
  M5 A;
  V5 B;
  for (int r = 0; r < 5; ++r) {
    for (int c = 0; c < 5; ++c) A(r, c) = in.A[5 * r + c];
    B(r) = in.B[r];
  }
  return design_lqr(A, B, in.control_period, lqr_weights(setup));
}

LqrLaw::LqrLaw(const std::array<double, 5>& K, double limit) : K_(K), limit_(limit) {
  if (!(limit > 0)) throw std::invalid_argument(fmt::format("LqrLaw: command limit {} V must be > 0", limit));
  for (double k : K)
    if (!std::isfinite(k)) throw std::invalid_argument("LqrLaw: gains must be finite");
}

Command LqrLaw::update(const Measurement& m) {
  const std::array<double, 5> x{m.vb, m.vw, m.fhyd, m.xb - m.xw, m.xw - m.xr};  // eq. 35
  double ea = 0;
  for (int i = 0; i < 5; ++i) ea -= K_[i] * x[i];
  return {m.seq, m.t, std::clamp(ea, -limit_, limit_)};
}

}  // namespace qcar::controller
