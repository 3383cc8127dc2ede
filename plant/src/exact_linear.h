#pragma once
// Exact discrete-time solution of a linear rig (private to plant).
//
// The passive rig without friction and without a nonlinear effect
// (RigModel::is_linear) is, in the states y = [Xb, Xb', Xw, pw] of eqs. 7-8
// in momentum form, exactly
//   y' = A y + B Xr(t),
// and over one interval [t0, t0 + h] the road Xr is the cubic Hermite
// polynomial of input.h. A cubic is the solution of u'''' = 0, so the
// augmented system z = [y, u, u', u'', u'''] is autonomous,
//   z' = M z,  M = [A B 0 0 0; 0 0 1 0 0; 0 0 0 1 0; 0 0 0 0 1; 0 0 0 0 0],
// and y(t0 + h) is the top block of exp(M h) z(t0): the exact solution, to
// rounding, with no step-size or tolerance in it (Van Loan's block form of
// the matrix exponential; the "first-order hold" of c2d, one order up).
// exp(M h) is computed once per interval length (Eigen's scaling and
// squaring Pade) and reused while h stays the same.
//
// The exponential acts on deviations from the static equilibrium at the
// road's value at t0, so a rig at rest stays exactly at rest.
//
// A and B are taken from the one right-hand side (RigModel): A is its exact
// Jacobian, B its response to a unit road displacement; for a linear model
// both are exact, so the equations are not written twice.

#include <Eigen/Dense>
#include <cmath>
#include <unsupported/Eigen/MatrixFunctions>

#include "qcar/plant/input.h"
#include "qcar/plant/rig_model.h"

namespace qcar::plant::detail {

class ExactLinear {
 public:
  static constexpr int N = 4;  ///< passive states
  static constexpr int M = N + 4;

  explicit ExactLinear(const RigModel& model) {
    const double zero[N] = {0, 0, 0, 0};
    double J[N * N];
    RigInputs in;
    in.xr = Hermite::hold(0, 1, 0.0);
    in.ua = Hermite::hold(0, 1, 0.0);
    model.jacobian(0.0, zero, in, Phase{}, J);
    for (int c = 0; c < N; ++c)
      for (int r = 0; r < N; ++r) A_(r, c) = J[c * N + r];
    double f0[N], f1[N];
    model.rhs(0.0, zero, in, Phase{}, f0);
    in.xr = Hermite::hold(0, 1, 1.0);
    model.rhs(0.0, zero, in, Phase{}, f1);
    for (int r = 0; r < N; ++r) B_(r) = f1[r] - f0[r];
    const auto e0 = model.equilibrium(0.0), e1 = model.equilibrium(1.0);
    for (int r = 0; r < N; ++r) eq_(r) = e1[r] - e0[r];  // y_eq(x) = x eq_
  }

  /// Advances y (N values) over [xr.t0, xr.t1] under the road xr. Returns
  /// false if the result is not finite (a non-finite input).
  bool advance(double* y, const Hermite& xr) {
    const double h = xr.t1 - xr.t0;
    // Periods built from sample times (k / rate) differ in the last bits of
    // t, which at t = 10 s is 2e-15 s, 2e-12 of a 1 ms period: a relative
    // 1e-9 of h (1e-12 s, a displacement error below 1e-12 m) keeps one
    // exponential for the run instead of one per period late in it.
    if (!(std::abs(h - h_) <= 1e-9 * h)) factor(h);
    // In deviations from the static equilibrium at the road's value at t0
    // (A y_eq(x) + B x = 0), so that a rig at rest stays exactly at rest
    // and the exponential acts on small numbers only.
    const double x0 = xr.y0;
    const double dy = xr.y1 - xr.y0;
    Eigen::Matrix<double, M, 1> z;
    for (int i = 0; i < N; ++i) z(i) = y[i] - x0 * eq_(i);
    // Derivatives of the Hermite cubic at t0 (of u - x0): 0, u', u'', u'''.
    z(N + 0) = 0.0;
    z(N + 1) = xr.d0;
    z(N + 2) = 2.0 * (3.0 * dy / h - 2.0 * xr.d0 - xr.d1) / h;
    z(N + 3) = 6.0 * (-2.0 * dy / h + xr.d0 + xr.d1) / (h * h);
    const Eigen::Matrix<double, N, 1> y1 = E_ * z;
    bool finite = true;
    for (int i = 0; i < N; ++i) {
      y[i] = x0 * eq_(i) + y1(i);
      finite = finite && std::isfinite(y[i]);
    }
    return finite;
  }

 private:
  void factor(double h) {
    Eigen::Matrix<double, M, M> Mz = Eigen::Matrix<double, M, M>::Zero();
    Mz.topLeftCorner<N, N>() = A_;
    Mz.block<N, 1>(0, N) = B_;
    for (int k = 0; k < 3; ++k) Mz(N + k, N + k + 1) = 1.0;
    const Eigen::Matrix<double, M, M> E = (Mz * h).exp();
    E_ = E.topRows<N>();
    h_ = h;
  }

  Eigen::Matrix<double, N, N> A_;
  Eigen::Matrix<double, N, 1> B_;
  Eigen::Matrix<double, N, 1> eq_;
  Eigen::Matrix<double, N, M> E_;
  double h_ = -1.0;
};

}  // namespace qcar::plant::detail
