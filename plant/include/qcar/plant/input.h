#pragma once
// Inputs of the rig over one integration interval.
//
// The plant is advanced one interval [t0, t1] at a time (one control period
// in closed loop, one sample step when driven from measured data). Over the
// interval each input is a cubic Hermite polynomial through its end values
// and end slopes: C1 across intervals for smooth signals (road displacement
// xr, measured `ua` with input_hold = smooth), constant for held signals (a
// controller's command under zero-order hold: Hermite::hold).
//
// The in-process simulation and the DDS plant process build these from the
// same samples with the same functions, which is what makes a lockstep DDS
// run bit-identical to `qcar simulate`.

#include <vector>

namespace qcar::plant {

struct Hermite {
  double t0 = 0, t1 = 0;  ///< interval [s]
  double y0 = 0, y1 = 0;  ///< values at t0, t1
  double d0 = 0, d1 = 0;  ///< slopes at t0, t1 (per second)

  /// A value held constant over [t0, t1] (zero-order hold).
  static Hermite hold(double t0, double t1, double y) { return {t0, t1, y, y, 0.0, 0.0}; }

  double value(double t) const {
    const double h = t1 - t0;
    if (h <= 0) return y0;
    const double s = (t - t0) / h;
    const double s2 = s * s, s3 = s2 * s;
    const double h00 = 2 * s3 - 3 * s2 + 1, h10 = s3 - 2 * s2 + s;
    const double h01 = -2 * s3 + 3 * s2, h11 = s3 - s2;
    return h00 * y0 + h10 * h * d0 + h01 * y1 + h11 * h * d1;
  }

  double slope(double t) const {
    const double h = t1 - t0;
    if (h <= 0) return d0;
    const double s = (t - t0) / h;
    const double s2 = s * s;
    const double g00 = (6 * s2 - 6 * s) / h, g10 = 3 * s2 - 4 * s + 1;
    const double g01 = (-6 * s2 + 6 * s) / h, g11 = 3 * s2 - 2 * s;
    return g00 * y0 + g10 * d0 + g01 * y1 + g11 * d1;
  }
};

/// Slopes for a C1 cubic Hermite through sampled data (t_i, y_i): centred
/// differences, one-sided at the ends (convention 8). Used for measured
/// inputs by `qcar simulate --inputs` and `qcar diagnose` alike, so both
/// drive the model with the same interpolant. An interpolation slope only:
/// the model never uses Xr' (the wheel is in momentum form).
inline std::vector<double> centred_slopes(const std::vector<double>& t, const std::vector<double>& y) {
  const std::size_t n = y.size();
  std::vector<double> d(n, 0.0);
  if (n < 2 || t.size() != n) return d;
  d[0] = (y[1] - y[0]) / (t[1] - t[0]);
  d[n - 1] = (y[n - 1] - y[n - 2]) / (t[n - 1] - t[n - 2]);
  for (std::size_t i = 1; i + 1 < n; ++i) d[i] = (y[i + 1] - y[i - 1]) / (t[i + 1] - t[i - 1]);
  return d;
}

}  // namespace qcar::plant
