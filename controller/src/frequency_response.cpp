// Frequency responses of the linear rig models (see frequency_response.h).
#include "qcar/controller/frequency_response.h"

#include <cmath>
#include <numbers>
#include <stdexcept>

#include <Eigen/Dense>
#include <fmt/format.h>

namespace qcar::controller {
namespace {

std::complex<double> jw(double f_hz) { return {0.0, 2.0 * std::numbers::pi * f_hz}; }

void check_band(const char* fn, double f_lo, double f_hi, int points) {
  if (!(f_lo > 0) || !(f_hi > f_lo) || points < 2)
    throw std::invalid_argument(fmt::format("{}: need 0 < f_lo < f_hi and >= 2 points (got {}, {}, {})", fn,
                                            f_lo, f_hi, points));
}

}  // namespace

std::complex<double> body_transfer_active(const plant::ActiveLinearModel& m, const std::array<double, 5>& K,
                                          double f_hz) {
  using Mat = Eigen::Matrix<std::complex<double>, 5, 5>;
  using Vec = Eigen::Matrix<std::complex<double>, 5, 1>;
  const Eigen::Matrix<double, 1, 5> Kr = Eigen::Map<const Eigen::Matrix<double, 1, 5>>(K.data());
  const Eigen::Matrix<double, 5, 5> Acl = m.A - m.B * Kr;  // eq. 38
  const Mat M = jw(f_hz) * Mat::Identity() - Acl.cast<std::complex<double>>();
  const Vec x = M.partialPivLu().solve(m.Gd.cast<std::complex<double>>());
  return x(0);  // C1 (sI - Acl)^-1 Gd
}

std::complex<double> body_transfer_passive(const plant::PassiveLinearModel& m, double f_hz) {
  using Mat = Eigen::Matrix<std::complex<double>, 4, 4>;
  using Vec = Eigen::Matrix<std::complex<double>, 4, 1>;
  const std::complex<double> s = jw(f_hz);
  const Mat M = s * Mat::Identity() - m.A.cast<std::complex<double>>();
  const Vec b = m.B.col(0).cast<std::complex<double>>() + s * m.B.col(1).cast<std::complex<double>>();
  return M.partialPivLu().solve(b)(0);
}

GainPeak gain_peak(const std::function<std::complex<double>(double)>& H, double f_lo, double f_hi, int points) {
  check_band("gain_peak", f_lo, f_hi, points);
  const double l0 = std::log(f_lo), l1 = std::log(f_hi);
  auto g = [&](double lf) { return std::abs(H(std::exp(lf))); };
  int best = 0;
  double gbest = -1;
  for (int i = 0; i < points; ++i) {
    const double v = g(l0 + (l1 - l0) * i / (points - 1));
    if (v > gbest) {
      gbest = v;
      best = i;
    }
  }
  // Golden-section refinement on [best - 1, best + 1] (in log f).
  double a = l0 + (l1 - l0) * std::max(best - 1, 0) / (points - 1);
  double b = l0 + (l1 - l0) * std::min(best + 1, points - 1) / (points - 1);
  const double r = (std::sqrt(5.0) - 1) / 2;
  double c = b - r * (b - a), d = a + r * (b - a);
  double gc = g(c), gd = g(d);
  for (int it = 0; it < 60 && b - a > 1e-12; ++it) {
    if (gc > gd) {
      b = d; d = c; gd = gc; c = b - r * (b - a); gc = g(c);
    } else {
      a = c; c = d; gc = gd; d = a + r * (b - a); gd = g(d);
    }
  }
  const double lm = 0.5 * (a + b);
  const double gm = g(lm);
  if (gm >= gbest) return {std::exp(lm), gm};
  return {std::exp(l0 + (l1 - l0) * best / (points - 1)), gbest};
}

std::vector<ResponsePoint> frequency_response(const std::function<std::complex<double>(double)>& H, double f_lo,
                                              double f_hi, int points) {
  check_band("frequency_response", f_lo, f_hi, points);
  std::vector<ResponsePoint> out;
  out.reserve(points);
  const double l0 = std::log(f_lo), l1 = std::log(f_hi);
  for (int i = 0; i < points; ++i) {
    const double f = std::exp(l0 + (l1 - l0) * i / (points - 1));
    const std::complex<double> h = H(f);
    out.push_back({f, std::abs(h), std::arg(h)});
  }
  return out;
}

}  // namespace qcar::controller
