// Pole-assignment design, the paper's appendix step by step (eqs. 40-54).
#include "qcar/controller/pole_assignment.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <fmt/format.h>

#include "qcar/config/load.h"
#include "qcar/plant/linear_model.h"

namespace qcar::controller {
namespace {

using Mat5 = Eigen::Matrix<double, 5, 5>;
using Vec5 = Eigen::Matrix<double, 5, 1>;

// Numerical rank threshold of step I: a singular value of the equilibrated
// Mc below this fraction of the largest counts as zero.
constexpr double kRankTolerance = 1e-10;

// Rank of Mc, robust to the wildly different scales of its rows (states in
// m/s, N, m) and columns (B ... A^4 B): rank is invariant to row and column
// scaling, so equilibrate first, then count singular values.
std::pair<int, double> numerical_rank(const Mat5& Mc) {
  Mat5 S = Mc;
  for (int it = 0; it < 8; ++it) {
    for (int i = 0; i < 5; ++i) {
      const double r = S.row(i).norm();
      if (r > 0) S.row(i) /= r;
    }
    for (int j = 0; j < 5; ++j) {
      const double c = S.col(j).norm();
      if (c > 0) S.col(j) /= c;
    }
  }
  const Eigen::JacobiSVD<Mat5> svd(S);
  const auto& sv = svd.singularValues();  // descending
  int rank = 0;
  for (int i = 0; i < 5; ++i)
    if (sv(0) > 0 && sv(i) > kRankTolerance * sv(0)) ++rank;
  return {rank, sv(0) > 0 ? sv(4) / sv(0) : 0.0};
}

// Ascending coefficients of prod (s - mu_i); throws if they are not real.
std::array<double, 6> poly_from_roots(const std::array<std::complex<double>, 5>& mu) {
  std::array<std::complex<double>, 6> c{};
  c[0] = 1.0;  // running product, degree grows by one per root
  for (int k = 0; k < 5; ++k) {
    for (int i = k + 1; i >= 1; --i) c[i] = c[i - 1] - mu[k] * c[i];
    c[0] = -mu[k] * c[0];
  }
  std::array<double, 6> r{};
  for (int i = 0; i < 6; ++i) {
    if (std::abs(c[i].imag()) > 1e-9 * std::max(1.0, std::abs(c[i])))
      throw std::invalid_argument(
          "design_pole_assignment: desired poles are not closed under complex conjugation");
    r[i] = c[i].real();
  }
  return r;
}

std::array<std::complex<double>, 5> sorted_eigenvalues(const Mat5& M) {
  const Eigen::EigenSolver<Mat5> es(M, false);
  if (es.info() != Eigen::Success) throw std::runtime_error("design_pole_assignment: eigenvalue solver failed");
  std::array<std::complex<double>, 5> ev;
  for (int i = 0; i < 5; ++i) ev[i] = es.eigenvalues()(i);
  // Slowest first, and +j before -j: the order of the paper's mu1..mu5.
  std::sort(ev.begin(), ev.end(), [](const auto& a, const auto& b) {
    return a.real() != b.real() ? a.real() > b.real() : a.imag() > b.imag();
  });
  return ev;
}

}  // namespace

std::array<double, 6> characteristic_polynomial(const Mat5& A) {
  // eq. 42: |sI - A| = s^5 - E1 s^4 + E2 s^3 - E3 s^2 + E4 s - E5, with E_k
  // the sum of the k x k principal minors of A (E1 = trace, E5 = |A|).
  std::array<double, 6> a{};
  a[5] = 1.0;
  for (int k = 1; k <= 5; ++k) {
    double Ek = 0;
    for (unsigned mask = 0; mask < 32u; ++mask) {
      if (std::popcount(mask) != k) continue;
      Eigen::MatrixXd sub(k, k);
      int r = 0;
      for (int i = 0; i < 5; ++i) {
        if (!(mask & (1u << i))) continue;
        int c = 0;
        for (int j = 0; j < 5; ++j)
          if (mask & (1u << j)) sub(r, c++) = A(i, j);
        ++r;
      }
      Ek += sub.partialPivLu().determinant();
    }
    a[5 - k] = (k % 2 == 0 ? 1.0 : -1.0) * Ek + 0.0;  // + 0.0: no "-0" for a vanishing coefficient
  }
  return a;
}

std::array<std::complex<double>, 5> desired_poles(const config::PoleAssignment& pa) {
  const double xi = pa.damping_ratio;
  if (!(xi > 0 && xi < 1))
    throw std::invalid_argument(fmt::format(
        "desired_poles: [controller.pole_assignment] damping_ratio {} must be in (0, 1) for a complex pair", xi));
  if (!(pa.natural_frequency > 0) || !(pa.fast_pole_factor > 0))
    throw std::invalid_argument(
        "desired_poles: [controller.pole_assignment] natural_frequency and fast_pole_factor must be > 0");
  const double wn = 2.0 * std::numbers::pi * pa.natural_frequency;  // [Hz] -> [rad/s]
  const double sigma = xi * wn;                                      // eq. 46
  const double wd = wn * std::sqrt(1.0 - xi * xi);                   // eq. 46
  const double fast = -pa.fast_pole_factor * sigma;                  // eq. 47: mu3..5 = -10 sigma
  return {std::complex<double>{-sigma, wd}, std::complex<double>{-sigma, -wd},  // eq. 45
          std::complex<double>{fast, 0.0}, std::complex<double>{fast, 0.0}, std::complex<double>{fast, 0.0}};
}

PaDesign design_pole_assignment(const Mat5& A, const Vec5& B, const std::array<std::complex<double>, 5>& poles,
                                const std::array<double, 5>& transducer_gains, double ad_gain) {
  if (!(ad_gain != 0) || !std::isfinite(ad_gain))
    throw std::invalid_argument(fmt::format("design_pole_assignment: A/D gain N = {} must be non-zero", ad_gain));
  PaDesign d;
  d.A = A;
  d.B = B;

  // Step I, eq. 40: Mc = [B AB A^2B A^3B A^4B]; eq. 41: rank and |Mc|.
  Vec5 col = B;
  for (int j = 0; j < 5; ++j) {
    d.Mc.col(j) = col;
    col = A * col;
  }
  d.controllability_det = d.Mc.fullPivLu().determinant();
  const auto [rank, ratio] = numerical_rank(d.Mc);
  d.controllability_rank = rank;
  d.controllability_sv_ratio = ratio;
  if (rank < 5)
    throw std::runtime_error(fmt::format(
        "design_pole_assignment: (A, B) is not controllable: rank Mc = {} < 5 (|Mc| = {:.6g}, "
        "equilibrated singular value ratio {:.3g}); no state feedback can place all poles",
        rank, d.controllability_det, ratio));

  // Step II, eq. 42: a0..a5 of |sI - A|.
  d.open_loop_poly = characteristic_polynomial(A);
  const auto& a = d.open_loop_poly;

  // Step III, eq. 44: W, the Hankel matrix [a1 a2 a3 a4 1; a2 a3 a4 1 0; ...].
  d.W.setZero();
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j)
      if (i + j + 1 <= 5) d.W(i, j) = a[i + j + 1];
  d.T = d.Mc * d.W;  // eq. 43: T = Mc W

  // Step IV, eqs. 45-47 (given), and step V, eq. 48: alpha0..alpha5.
  d.desired_poles = poles;
  d.desired_poly = poly_from_roots(poles);

  // Step VI, eqs. 51-53: delta_i = alpha_i - a_i, K = [delta0 .. delta4] T^-1.
  // (T^-1 A T is the controllable canonical form with the last row
  // [-a0 .. -a4], so K T = [delta0 .. delta4], lowest power first.)
  Vec5 delta;
  for (int i = 0; i < 5; ++i) delta(i) = d.desired_poly[i] - a[i];  // eq. 51
  // Partial pivoting: FullPivLU's solve would zero the components it deems
  // rank-deficient by an absolute threshold, and Mc's columns span ~15
  // decades. T is invertible when Mc is (W is triangular with unit anti-diagonal).
  const Vec5 Kt = d.T.transpose().partialPivLu().solve(delta);  // K^T = T^-T delta (eq. 53)
  for (int i = 0; i < 5; ++i) d.K[i] = Kt(i);

  // Cross-check, Ackermann: K = [0 0 0 0 1] Mc^-1 phi(A),
  // phi(A) = alpha0 I + alpha1 A + ... + A^5.
  Mat5 phi = Mat5::Zero(), Ai = Mat5::Identity();
  for (int i = 0; i <= 5; ++i) {
    phi += d.desired_poly[i] * Ai;
    Ai = Ai * A;
  }
  const Vec5 e5 = Vec5::Unit(4);
  const Vec5 q = d.Mc.transpose().partialPivLu().solve(e5);  // q^T = e5^T Mc^-1
  const Eigen::Matrix<double, 1, 5> Kack = q.transpose() * phi;
  for (int i = 0; i < 5; ++i) d.K_ackermann[i] = Kack(i);

  // eq. 54: K1 = N^-1 K K2, K2 = diag(I2, J2, H2, F2, L2). (Eq. 36 as printed,
  // K = N K1 K2, would divide by K2; the paper's own K and K1 follow eq. 54.)
  for (int i = 0; i < 5; ++i) d.K1[i] = d.K[i] * transducer_gains[i] / ad_gain;

  // Eq. 38: the regulator poles, eig(A - B K).
  const Eigen::Matrix<double, 1, 5> Kr = Kt.transpose();
  d.closed_loop_poles = sorted_eigenvalues(A - B * Kr);
  return d;
}

PaDesign design_pole_assignment(const config::Params& params) {
  const plant::ActiveLinearModel m = plant::active_linear_model(params);  // eq. 35
  PaDesign d = design_pole_assignment(m.A, m.B, desired_poles(params.pole_assignment),
                                      params.servovalve.transducer_gains, params.servovalve.ad_gain);
  d.paper_design_set = params.paper_design_applied;
  return d;
}

PaDesign design_for_law(const config::Params& params) {
  // Convention 12: by default the gains come from the [paper_design] set.
  if (params.pole_assignment.design_set == config::DesignSet::PaperDesign)
    return design_pole_assignment(config::apply_preset(params, config::Preset::PaperDesign));
  return design_pole_assignment(params);
}

}  // namespace qcar::controller
