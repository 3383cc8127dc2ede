#pragma once
// LQR on the linear model of eq. 35, designed for the sampled law it is
// (docs/laws.md):
//
//   x = [Xb', Xw', Fhyd, Xb - Xw, Xw - Xr],   x' = A x + B ea   (eq. 35, Xr' = 0)
//   the law samples x_k every h = 1/control_rate and holds ea_k (zero-order
//   hold), so exactly, between samples,
//     x_{k+1} = Ad x_k + Bd ea_k,   [Ad Bd; 0 1] = exp([A B; 0 0] h)
//   minimise  J = sum_k x_k' Q x_k + r ea_k^2,  Q = diag(q)
//   X = Ad' X Ad - Ad' X Bd (r + Bd' X Bd)^-1 Bd' X Ad + Q   (DARE)
//   K = (r + Bd' X Bd)^-1 Bd' X Ad,   ea_k = -K x_k, limited to +-voltage_limit.
//
// The DARE is solved by the structured doubling algorithm (Chu, Fan, Lin
// 2005): A0 = Ad, G0 = Bd r^-1 Bd', H0 = Q, W = I + Gk Hk,
//   A_{k+1} = Ak W^-1 Ak, G_{k+1} = Gk + Ak W^-1 Gk Ak', H_{k+1} = Hk + Ak' Hk W^-1 Ak,
// Hk -> X quadratically.
#include <array>
#include <complex>

#include <Eigen/Dense>

#include "qcar/controller/law.h"
#include "qcar/controller/law_setup.h"

namespace qcar::controller {

struct LqrWeights {
  /// diag Q for [Xb', Xw', Fhyd, Xb - Xw, Xw - Xr]; Bryson's rule 1/max^2 with
  /// 0.05 m/s, 1 m/s, 2000 N, 0.02 m, 0.005 m.
  std::array<double, 5> q{400.0, 1.0, 2.5e-7, 2500.0, 4.0e4};
  double r = 0.04;  ///< on ea [1/V^2]: 1/(5 V)^2
};

struct LqrDesign {
  Eigen::Matrix<double, 5, 5> Ad;
  Eigen::Matrix<double, 5, 1> Bd;
  Eigen::Matrix<double, 5, 5> X;   ///< the DARE's stabilising solution
  std::array<double, 5> K{};
  std::array<std::complex<double>, 5> closed_loop_poles{};  ///< eig(Ad - Bd K), |z| < 1
  int iterations = 0;
  double residual = 0;  ///< ||DARE(X)|| / ||X|| (Frobenius)
};

/// [Ad Bd] of the zero-order hold at period h.
std::pair<Eigen::Matrix<double, 5, 5>, Eigen::Matrix<double, 5, 1>> discretize_zoh(
    const Eigen::Matrix<double, 5, 5>& A, const Eigen::Matrix<double, 5, 1>& B, double h);

/// Throws std::invalid_argument for weights that are not >= 0 (q) / > 0 (r),
/// std::runtime_error when the doubling does not converge or the loop is not stable.
LqrDesign design_lqr(const Eigen::Matrix<double, 5, 5>& A, const Eigen::Matrix<double, 5, 1>& B, double h,
                     const LqrWeights& w);

/// Config keys q_vb, q_vw, q_fhyd, q_susp, q_tyre, r (defaults LqrWeights).
LqrWeights lqr_weights(const LawSetup& setup);

class LqrLaw final : public ControlLaw {
 public:
  LqrLaw(const std::array<double, 5>& K, double limit);
  Command update(const Measurement& m) override;
  std::string name() const override { return "lqr"; }
  const std::array<double, 5>& gains() const { return K_; }

 private:
  std::array<double, 5> K_;
  double limit_;
};

/// Designs on setup's model (A, B, h) with its config's weights.
LqrDesign design_lqr(const LawSetup& setup);

}  // namespace qcar::controller
