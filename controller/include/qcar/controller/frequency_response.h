#pragma once
// Frequency responses of the linear rig models (road to body).
//
// Active closed loop (eq. 35 with ea = -K x, eq. 38):
//   x' = (A - B K) x + Gd Xr',  Xb' = x1
//   => s Xb = C1 (sI - Acl)^-1 Gd s Xr  =>  Xb/Xr = C1 (sI - Acl)^-1 Gd,  C1 = e1^T
// Passive rig (eqs. 7-8), x = [Xb, Xb', Xw, Xw'], x' = A x + B [Xr, Xr']^T:
//   Xb/Xr = e1^T (sI - A)^-1 (B_xr + s B_vr)
// s = j 2 pi f.

#include <array>
#include <complex>
#include <functional>
#include <vector>

#include "qcar/plant/linear_model.h"

namespace qcar::controller {

/// Xb/Xr of the active rig under ea = -K x at f [Hz]. An all-zero K gives
/// the open loop (valve at null).
std::complex<double> body_transfer_active(const plant::ActiveLinearModel& m,
                                          const std::array<double, 5>& K, double f_hz);

/// Xb/Xr of the passive rig at f [Hz].
std::complex<double> body_transfer_passive(const plant::PassiveLinearModel& m, double f_hz);

struct GainPeak {
  double f_hz = 0;  ///< where |H| is largest [Hz]
  double gain = 0;  ///< max |H|
};

/// The largest |H(f)| over [f_lo, f_hi] [Hz]: a log-spaced scan of `points`
/// frequencies, refined by golden-section search around the best one.
GainPeak gain_peak(const std::function<std::complex<double>(double)>& H, double f_lo, double f_hi,
                   int points = 2000);

struct ResponsePoint {
  double f_hz, gain, phase_rad;
};

/// |H| and arg H at `points` log-spaced frequencies in [f_lo, f_hi].
std::vector<ResponsePoint> frequency_response(const std::function<std::complex<double>(double)>& H,
                                              double f_lo, double f_hi, int points);

}  // namespace qcar::controller
