// ISO 2631-1 Wk weighting (see iso2631.h).
#include "qcar/sim/iso2631.h"

#include <array>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <fmt/format.h>

namespace qcar::sim {

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double f1 = 0.4, f2 = 100.0, f3 = 12.5, f4 = 12.5, f5 = 2.37, f6 = 3.35;
const double Q1 = 1.0 / std::sqrt(2.0), Q2 = 1.0 / std::sqrt(2.0);
constexpr double Q4 = 0.63, Q5 = 0.91, Q6 = 0.91;

/// Analog biquad (b2 s^2 + b1 s + b0) / (a2 s^2 + a1 s + a0) with its corner w0.
struct Analog {
  double b2, b1, b0, a2, a1, a0, w0;
  std::complex<double> at(std::complex<double> s) const {
    return (b2 * s * s + b1 * s + b0) / (a2 * s * s + a1 * s + a0);
  }
};

std::array<Analog, 4> sections() {
  const double w1 = 2 * kPi * f1, w2 = 2 * kPi * f2, w3 = 2 * kPi * f3, w4 = 2 * kPi * f4, w5 = 2 * kPi * f5,
               w6 = 2 * kPi * f6;
  return {{
      {1, 0, 0, 1, w1 / Q1, w1 * w1, w1},                            // Hh
      {0, 0, w2 * w2, 1, w2 / Q2, w2 * w2, w2},                      // Hl
      {0, 1 / w3, 1, 1 / (w4 * w4), 1 / (Q4 * w4), 1, w4},           // Ht
      {1, w5 / Q5, w5 * w5, 1, w6 / Q6, w6 * w6, std::sqrt(w5 * w6)}  // Hs
  }};
}

struct Biquad {
  double b0, b1, b2, a1, a2;  // y = b0 x + b1 x1 + b2 x2 - a1 y1 - a2 y2
  double x1 = 0, x2 = 0, y1 = 0, y2 = 0;
  double step(double x) {
    const double y = b0 * x + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
    x2 = x1;
    x1 = x;
    y2 = y1;
    y1 = y;
    return y;
  }
};

/// s = K (z - 1)/(z + 1), K = w0 / tan(w0 T / 2): exact at w0.
Biquad bilinear(const Analog& a, double fs) {
  const double K = a.w0 / std::tan(a.w0 / (2 * fs)), K2 = K * K;
  const double n0 = a.b2 * K2 + a.b1 * K + a.b0, n1 = 2 * (a.b0 - a.b2 * K2), n2 = a.b2 * K2 - a.b1 * K + a.b0;
  const double d0 = a.a2 * K2 + a.a1 * K + a.a0, d1 = 2 * (a.a0 - a.a2 * K2), d2 = a.a2 * K2 - a.a1 * K + a.a0;
  return {n0 / d0, n1 / d0, n2 / d0, d1 / d0, d2 / d0};
}

}  // namespace

double wk_gain(double f_hz) {
  const std::complex<double> s(0, 2 * kPi * f_hz);
  std::complex<double> h = 1;
  for (const auto& a : sections()) h *= a.at(s);
  return std::abs(h);
}

std::vector<double> wk_filter(const std::vector<double>& x, double fs) {
  if (!(fs >= 400))
    throw std::invalid_argument(fmt::format("wk_filter: sample rate {} Hz is below 400 Hz (the 100 Hz band limit)", fs));
  std::array<Biquad, 4> bq;
  const auto sec = sections();
  for (int i = 0; i < 4; ++i) bq[i] = bilinear(sec[i], fs);
  std::vector<double> y;
  y.reserve(x.size());
  for (double v : x) {
    for (auto& b : bq) v = b.step(v);
    y.push_back(v);
  }
  return y;
}

WeightedFigures wk_figures(const std::vector<double>& x, double fs) {
  WeightedFigures w;
  if (x.empty()) return w;
  const auto y = wk_filter(x, fs);
  double s2 = 0, s4 = 0, peak = 0;
  for (double v : y) {
    s2 += v * v;
    s4 += v * v * v * v;
    peak = std::max(peak, std::abs(v));
  }
  w.aw_rms = std::sqrt(s2 / static_cast<double>(y.size()));
  w.crest = w.aw_rms > 0 ? peak / w.aw_rms : 0;
  w.vdv = std::pow(s4 / fs, 0.25);
  return w;
}

}  // namespace qcar::sim
