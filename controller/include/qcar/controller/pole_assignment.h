#pragma once
// Pole-assignment design, the paper's appendix step by step (eqs. 40-54).
//
//  I    Mc = [B AB A^2B A^3B A^4B], rank and |Mc|               (eqs. 40-41)
//  II   |sI - A| = a0 + a1 s + ... + a4 s^4 + s^5               (eq. 42)
//  III  T = Mc W, W the Hankel matrix of a1..a4, 1              (eqs. 43-44)
//  IV   mu1,2 = -sigma +- j wd, mu3..5 = -factor sigma,
//       sigma = xi wn, wd = wn sqrt(1 - xi^2)                   (eqs. 45-47)
//  V    prod (s - mu_i) = alpha0 + ... + alpha4 s^4 + s^5        (eq. 48)
//  VI   K = [alpha_i - a_i] T^-1,  K1 = N^-1 K K2                (eqs. 50-54)
// Cross-checked with Ackermann's formula K = e5^T Mc^-1 phi(A).

#include <array>
#include <complex>
#include <vector>

#include <Eigen/Dense>

#include "qcar/config/params.h"

namespace qcar::controller {

struct PaDesign {
  Eigen::Matrix<double, 5, 5> A;
  Eigen::Matrix<double, 5, 1> B;
  Eigen::Matrix<double, 5, 5> Mc;
  int controllability_rank = 0;
  double controllability_det = 0;
  std::array<double, 6> open_loop_poly{};   ///< a0..a5 ascending (a5 = 1)
  Eigen::Matrix<double, 5, 5> W;
  Eigen::Matrix<double, 5, 5> T;
  std::array<std::complex<double>, 5> desired_poles{};
  std::array<double, 6> desired_poly{};     ///< alpha0..alpha5 ascending
  std::array<double, 5> K{};                ///< eq. 53
  std::array<double, 5> K_ackermann{};      ///< cross-check
  std::array<double, 5> K1{};               ///< eq. 54
  std::array<std::complex<double>, 5> closed_loop_poles{};  ///< eig(A - BK)
  bool paper_design_set = false;            ///< designed on the [paper_design] values
  /// Smallest / largest singular value of the row- and column-equilibrated
  /// Mc: the numerical rank test (rank = count above 1e-10 of the largest).
  double controllability_sv_ratio = 0;
};

/// Step II: |sI - A| = a0 + a1 s + ... + s^5, ascending (eq. 42), from the
/// sums of the principal minors of A (a_{5-k} = (-1)^k E_k).
std::array<double, 6> characteristic_polynomial(const Eigen::Matrix<double, 5, 5>& A);

/// Step IV: mu1,2 = -sigma +- j wd, mu3..5 = -factor sigma (eqs. 45-47),
/// wn = 2 pi natural_frequency [Hz -> rad/s].
std::array<std::complex<double>, 5> desired_poles(const config::PoleAssignment& pa);

/// Steps I-VI on a given (A, B) and desired poles (closed under conjugation),
/// with K1 = N^-1 K K2 (eq. 54), K2 = diag(transducer_gains).
/// Throws std::runtime_error if (A, B) is not controllable.
PaDesign design_pole_assignment(const Eigen::Matrix<double, 5, 5>& A, const Eigen::Matrix<double, 5, 1>& B,
                                const std::array<std::complex<double>, 5>& poles,
                                const std::array<double, 5>& transducer_gains, double ad_gain);

/// Designs on the linear model of `params` as given (apply a preset first).
/// Throws std::runtime_error if (A, B) is not controllable.
PaDesign design_pole_assignment(const config::Params& params);

/// The design the default PA law uses: on the set named by
/// params.pole_assignment.design_set (convention 12).
PaDesign design_for_law(const config::Params& params);

}  // namespace qcar::controller
