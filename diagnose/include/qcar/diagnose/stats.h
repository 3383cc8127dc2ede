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

/// An autoregressive noise model e_t = x_t - sum_j a_j x_{t-j}, e white with
/// variance `innovation_var` (Yule-Walker, Levinson-Durbin recursion). The
/// diagnosis fits it to a sample of the residual it would see if the model
/// were right (white measurement noise at the floor plus the road sensor's
/// noise passed through the model) and prewhitens every residual with it,
/// so that sums of squares are chi-square and the whiteness test means
/// "consistent with the noise" (issue 13, class 1).
struct ArModel {
  std::vector<double> a;      ///< a_1..a_p (empty: white)
  double innovation_var = 1;  ///< var(e)
  double variance = 1;        ///< var(x) of the sample it was fitted to
  /// (1 - sum a)^-2 var(e) / var(x): the long-run variance over the plain
  /// variance, i.e. how much a sum of n samples varies more than white noise.
  double long_run_factor() const;
};
/// AR(p) by Yule-Walker; the order p <= max_order minimises Akaike's
/// criterion n ln(var(e)) + 2p (0 = white).
ArModel fit_ar(const std::vector<double>& x, int max_order);
/// e_i = (x_i - sum_j a_j x_{i-j}) / sqrt(innovation_var) for i in
/// [begin, end), using x before `begin` where there is some (x_{<0} = 0).
std::vector<double> whiten(const ArModel& m, const std::vector<double>& x, std::size_t begin, std::size_t end);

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
