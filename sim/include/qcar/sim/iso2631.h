#pragma once
// ISO 2631-1:1997 frequency weighting Wk (vertical whole-body vibration,
// Annex A), as a digital filter for the sampled body acceleration.
//
//   Wk(s) = Hh(s) Hl(s) Ht(s) Hs(s), w_i = 2 pi f_i
//   band limiting   Hh = s^2 / (s^2 + w1 s/Q1 + w1^2)            f1 = 0.4 Hz, Q1 = 1/sqrt 2
//                   Hl = w2^2 / (s^2 + w2 s/Q2 + w2^2)           f2 = 100 Hz, Q2 = 1/sqrt 2
//   a-v transition  Ht = (1 + s/w3) / (1 + s/(Q4 w4) + s^2/w4^2) f3 = f4 = 12.5 Hz, Q4 = 0.63
//   upward step     Hs = (s^2 + w5 s/Q5 + w5^2) / (s^2 + w6 s/Q6 + w6^2)   (= the standard's
//                        (1 + s/(Q5 w5) + s^2/w5^2)/(1 + s/(Q6 w6) + s^2/w6^2) (w5/w6)^2)
//                   f5 = 2.37 Hz, Q5 = 0.91, f6 = 3.35 Hz, Q6 = 0.91
// Each section is discretised by the bilinear transform prewarped at its own
// corner frequency. The weighting applies (here) at sample rates >= 400 Hz
// (four times the 100 Hz band limit).
//
// The basic method (weighted RMS a_w) holds for crest factors up to 9
// (ISO 2631-1, 6.2.1); above, as on a step, the fourth-power vibration dose
// value VDV = (int a_w^4 dt)^(1/4) [m/s^1.75] is the figure (6.3.2).
#include <complex>
#include <vector>

namespace qcar::sim {

/// |Wk(j 2 pi f)| of the analog weighting (the standard's formulas).
double wk_gain(double f_hz);

/// The Wk-weighted signal of x sampled at fs [Hz] (zero initial state).
/// Throws std::invalid_argument for fs < 400 Hz.
std::vector<double> wk_filter(const std::vector<double>& x, double fs);

struct WeightedFigures {
  double aw_rms = 0;  ///< weighted RMS a_w [m/s^2]
  double crest = 0;   ///< max |a_w| / a_w_rms
  double vdv = 0;     ///< [m/s^1.75]
};

/// The figures of the Wk-weighted x (fs [Hz]).
WeightedFigures wk_figures(const std::vector<double>& x, double fs);

}  // namespace qcar::sim
