#pragma once
// Statistics of residuals: noise-floor estimation, whiteness, significance.
//
// The diagnosis compares measured - simulated residuals against the
// measurement-noise floor. Everything here works on plain sample vectors and
// is tested on synthetic signals (diagnose/test/stats_test.cpp).

#include <cstddef>
#include <string>
#include <vector>

namespace qcar::diagnose {

/// Root mean square of x[begin, end).
double rms(const std::vector<double>& x, std::size_t begin = 0, std::size_t end = static_cast<std::size_t>(-1));

/// Noise standard deviation of a sampled signal y = s + e, e white, from its
/// high-frequency content: the m-th order difference of a smooth s is
/// negligible, that of e has variance C(2m, m) var(e). The central 90 % of
/// the |differences| are used (robust to steps and transients) and the
/// truncation is corrected for a Gaussian. Order m = 4.
double difference_noise_std(const std::vector<double>& y);

/// Quantisation step of a signal whose values lie on a grid (0 if not
/// quantised): the smallest positive gap between distinct values, accepted
/// when the gaps are whole multiples of it.
double quantisation_step(const std::vector<double>& y);

/// Noise floor of a measured channel: max(difference estimate, q / sqrt 12).
/// When the baseline residual is given, the difference estimate is the
/// smaller of that of the signal and that of the residual (the residual has
/// the signal's fast content removed, so it is the better estimate when the
/// signal itself has content near the Nyquist frequency).
double noise_floor(const std::vector<double>& measured, const std::vector<double>* residual = nullptr);

/// Sample autocorrelation rho_1..rho_h of x (mean removed).
std::vector<double> autocorrelation(const std::vector<double>& x, int max_lag);

/// Ljung-Box portmanteau test of whiteness with h lags.
struct WhitenessTest {
  double q = 0;        ///< Q = n (n + 2) sum rho_k^2 / (n - k)
  int lags = 0;        ///< h
  double p_value = 1;  ///< P(chi2_h > Q); small = not white
  double rho1 = 0;     ///< lag-1 autocorrelation
  /// Mean of rho_k over k = 1..h: the fraction of the residual's power that
  /// is correlated over the lags (about 0 for white noise, about the
  /// structured fraction b^2 / (b^2 + sigma^2) for a slow model error b).
  double structured_fraction = 0;
};
WhitenessTest ljung_box(const std::vector<double>& x, int lags);

/// Largest |normalised cross-correlation| between residual r and input u
/// over lags 0..max_lag (u leading r), and the 99 % bound 2.576 / sqrt(n)
/// of white residuals.
struct CrossCorrelation {
  double max_abs = 0;
  int at_lag = 0;
  double bound99 = 0;
};
CrossCorrelation cross_correlation(const std::vector<double>& r, const std::vector<double>& u, int max_lag);

/// Regularised upper incomplete gamma Q(a, x) = Gamma(a, x) / Gamma(a).
double gamma_q(double a, double x);
/// P(chi2_k > x).
double chi2_sf(double x, double k);
/// The x with P(chi2_k > x) = alpha (bisection on chi2_sf).
double chi2_isf(double alpha, double k);

/// Where in a record the residual power concentrates: mean r^2 inside the
/// mask over mean r^2 outside it (1 = no concentration).
struct Concentration {
  std::string region;
  double fraction_of_samples = 0;  ///< share of samples in the region
  double power_ratio = 1;          ///< mean r^2 inside / mean r^2 outside
  double share_of_excess = 0;      ///< share of the excess power sum(r^2 - s^2) inside
};
Concentration concentration(const std::string& region, const std::vector<double>& r,
                            const std::vector<char>& mask, double noise_std);

}  // namespace qcar::diagnose
