#pragma once
// Statistics of residuals: noise-floor estimation, whiteness, significance.
//
// The diagnosis compares measured - simulated residuals against the
// measurement-noise floor. Everything here works on plain sample vectors and
// is tested on synthetic signals (diagnose/test/stats_test.cpp).

#include <cstddef>
#include <cstdint>
#include <random>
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

/// A sensor's measurement noise: a white part plus an AR part of one or two
/// equal poles, e_k = rho e_{k-1} + w_k, or that filtered once more (a
/// transducer whose output is filtered by one or two first-order stages is
/// correlated in time). Estimated from the high-frequency band of a signal
/// or a residual (sensor_noise), where a smooth signal and a model's error
/// carry little power, and extrapolated to the low frequencies by its form.
struct SensorNoise {
  double white = 0;        ///< standard deviation of the white part
  double ar = 0;           ///< stationary standard deviation of the AR(1) part
  double rho = 0;          ///< its pole
  int order = 1;           ///< poles at rho (1: AR(1); 2: AR(2) with a double pole)
  bool coloured = false;   ///< the AR(1) part is significant (else white = the whole estimate)
  double band_lo_hz = 0;   ///< the band [band_lo_hz, Nyquist] it was estimated on
  /// Whittle log-likelihood gain of white + AR(1) over white alone on that band.
  double evidence = 0;
  double std() const;
  /// Power spectral density at normalised angular frequency w (rad/sample),
  /// in variance per unit of w/pi (white noise of variance s^2: s^2).
  double density(double w) const;
};
/// The noise of y sampled at `rate_hz`, from the median (robust to
/// transients: bumps, stick-slip) Welch periodogram of its second
/// difference (which removes drift and a smooth signal's leakage) on the
/// band above max(15 Hz, rate/100) (quarter-second segments), fitted by Whittle's likelihood. `known`
/// is a noise sample already accounted for (the road sensor's noise passed
/// on by the model): its periodogram is taken out first. `band_lo_hz` > 0
/// sets the band's start; `fixed_rho` >= 0, `fixed_order` > 0 and
/// `fixed_frac` >= 0 fix the pole, its order and the AR part's share of the
/// variance (the level is still fitted). Coloured when the AR
/// form (pure, or beside a white part, which must gain 2 more) gains at
/// least `min_evidence` in Whittle's log-likelihood over white noise.
SensorNoise sensor_noise(const std::vector<double>& y, double rate_hz, const std::vector<double>* known = nullptr,
                         double band_lo_hz = 0, double fixed_rho = -1, int fixed_order = 0,
                         double fixed_frac = -1, double min_evidence = 3.0);
/// n samples of the noise (stationary from the first sample).
std::vector<double> sample_noise(const SensorNoise& m, std::size_t n, std::mt19937_64& gen);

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

/// The two residual tests of System Identification's `resid`, on a residual
/// e prewhitened by the noise model (so that under "the model is right" it
/// is white and independent of the inputs, and the bands hold whatever the
/// input's colour):
/// - whiteness: the autocorrelation rho_e(k), k = 1..lags, with the 99 %
///   band +-2.576 / sqrt(n);
/// - independence: the cross-correlation rho_eu(k) of e with an input u at
///   k = -lags..lags (positive k: u leads e by k samples: an input's effect
///   k samples back that the model lacks; negative k: e leads u, feedback),
///   with the same band.
struct ResidualTest {
  std::string input;           ///< "" for the whiteness test, else the input's name
  int min_lag = 1;             ///< lag of values[0]
  std::vector<double> values;  ///< rho at min_lag, min_lag + 1, ...
  double bound99 = 0;
  double peak = 0;             ///< largest |rho|
  int peak_lag = 0;
  int outside = 0;             ///< lags outside the band
};
ResidualTest whiteness_test(const std::vector<double>& e, int lags);
ResidualTest independence_test(const std::vector<double>& e, const std::vector<double>& u, int lags,
                               const std::string& input);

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
