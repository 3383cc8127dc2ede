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

}  // namespace qcar::plant
