// Residual statistics on synthetic signals with known answers.
#include "qcar/diagnose/stats.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace qcar::diagnose {
namespace {

std::vector<double> smooth_plus_noise(std::size_t n, double h, double sigma, double q, unsigned seed) {
  std::mt19937_64 gen(seed);
  std::normal_distribution<double> e(0.0, sigma);
  std::vector<double> y(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) * h;
    // A step response and a 1.7 Hz mode of 50 mm, like a body record.
    double s = 0.05 * std::sin(2 * M_PI * 1.7 * t) + (t > 2 ? 0.03 * (1 - std::exp(-(t - 2) / 0.3)) : 0.0);
    s += sigma > 0 ? e(gen) : 0.0;
    y[i] = q > 0 ? q * std::round(s / q) : s;
  }
  return y;
}

TEST(NoiseFloor, RecoversWhiteNoiseUnderASmoothSignal) {
  for (double sigma : {1e-5, 1e-4}) {
    const auto y = smooth_plus_noise(10000, 1e-3, sigma, 0.0, 3);
    EXPECT_NEAR(difference_noise_std(y), sigma, 0.05 * sigma) << sigma;
  }
}

TEST(NoiseFloor, AddsQuantisationWhenNoiseIsBelowTheStep) {
  const double q = 1e-5;
  const auto y = smooth_plus_noise(10000, 1e-3, 0.0, q, 3);
  EXPECT_NEAR(quantisation_step(y), q, 1e-9);
  EXPECT_NEAR(noise_floor(y), q / std::sqrt(12.0), 0.2 * q);
  // Noise above the step: the floor is the noise (quantisation adds q^2/12).
  const auto y2 = smooth_plus_noise(10000, 1e-3, 4e-5, q, 5);
  const double expected = std::sqrt(4e-5 * 4e-5 + q * q / 12);
  EXPECT_NEAR(noise_floor(y2), expected, 0.07 * expected);
}

TEST(NoiseFloor, UnquantisedSignalHasNoStep) {
  const auto y = smooth_plus_noise(5000, 1e-3, 1e-5, 0.0, 9);
  EXPECT_EQ(quantisation_step(y), 0.0);
}

TEST(Chi2, MatchesKnownQuantiles) {
  EXPECT_NEAR(chi2_sf(3.841458820694124, 1), 0.05, 1e-9);
  EXPECT_NEAR(chi2_sf(18.307038053275146, 10), 0.05, 1e-9);
  EXPECT_NEAR(chi2_isf(0.001, 3), 16.26623619623813, 1e-6);
  EXPECT_NEAR(chi2_sf(0.0, 4), 1.0, 1e-15);
  EXPECT_NEAR(gamma_q(1.0, 2.0), std::exp(-2.0), 1e-12);
}

TEST(LjungBox, WhiteNoisePassesAndAFilteredOneFails) {
  std::mt19937_64 gen(11);
  std::normal_distribution<double> e(0.0, 1.0);
  std::vector<double> w(5000), ar(5000);
  double a = 0;
  for (std::size_t i = 0; i < w.size(); ++i) {
    w[i] = e(gen);
    a = 0.8 * a + w[i];
    ar[i] = a;
  }
  const auto tw = ljung_box(w, 20);
  EXPECT_GT(tw.p_value, 0.01);
  EXPECT_LT(std::abs(tw.structured_fraction), 0.03);
  const auto ta = ljung_box(ar, 20);
  EXPECT_LT(ta.p_value, 1e-10);
  EXPECT_NEAR(ta.rho1, 0.8, 0.03);
  EXPECT_GT(ta.structured_fraction, 0.2);
}

TEST(CrossCorrelation, FindsTheLagOfADelayedCopy) {
  std::mt19937_64 gen(2);
  std::normal_distribution<double> e(0.0, 1.0);
  std::vector<double> u(4000), r(4000, 0.0);
  for (auto& v : u) v = e(gen);
  for (std::size_t i = 5; i < r.size(); ++i) r[i] = 0.5 * u[i - 5] + e(gen);
  const auto c = cross_correlation(r, u, 10);
  EXPECT_EQ(c.at_lag, 5);
  EXPECT_GT(c.max_abs, 10 * c.bound99);
}

TEST(Concentration, LocatesExcessPower) {
  std::vector<double> r(1000, 1.0);
  std::vector<char> mask(1000, 0);
  for (std::size_t i = 0; i < 100; ++i) {
    mask[i] = 1;
    r[i] = 3.0;
  }
  const auto c = concentration("reversals", r, mask, 1.0);
  EXPECT_NEAR(c.fraction_of_samples, 0.1, 1e-12);
  EXPECT_NEAR(c.power_ratio, 9.0, 1e-12);
  EXPECT_NEAR(c.share_of_excess, 1.0, 1e-12);
}

}  // namespace
}  // namespace qcar::diagnose

namespace qcar::diagnose {
namespace {

// The noise model: an AR(2) process is recovered, and prewhitening by it
// leaves white noise (Ljung-Box passes) where the raw series fails.
TEST(ArModel, RecoversAnAr2ProcessAndWhitensIt) {
  std::mt19937_64 g(5);
  std::normal_distribution<double> e(0, 1);
  std::vector<double> x(20000);
  for (std::size_t i = 2; i < x.size(); ++i) x[i] = 1.2 * x[i - 1] - 0.5 * x[i - 2] + e(g);
  const ArModel m = fit_ar(x, 40);
  ASSERT_GE(m.a.size(), 2u);
  EXPECT_NEAR(m.a[0], 1.2, 0.03);
  EXPECT_NEAR(m.a[1], -0.5, 0.03);
  EXPECT_NEAR(m.innovation_var, 1.0, 0.05);
  EXPECT_LT(ljung_box(x, 20).p_value, 1e-6);
  EXPECT_GT(ljung_box(whiten(m, x, 100, x.size()), 20).p_value, 1e-3);
}

TEST(ArModel, WhiteNoiseGetsOrderZero) {
  std::mt19937_64 g(6);
  std::normal_distribution<double> e(0, 2);
  std::vector<double> x(5000);
  for (auto& v : x) v = e(g);
  const ArModel m = fit_ar(x, 40);
  EXPECT_LE(m.a.size(), 2u);
  EXPECT_NEAR(m.innovation_var, 4.0, 0.3);
}

}  // namespace
}  // namespace qcar::diagnose

namespace qcar::diagnose {
namespace {

// A filtered transducer's noise under a body-like signal: the band estimate
// finds its colour, its pole and its level; white noise stays white.
TEST(SensorNoise, RecoversAnAr1NoiseUnderASmoothSignal) {
  for (const double rho : {0.5, 0.8}) {
    std::mt19937_64 g(11);
    std::normal_distribution<double> u(0, 1);
    const double sigma = 2e-5, h = 1e-3;
    auto y = smooth_plus_noise(6000, h, 0, 0, 1);
    double a = sigma * u(g);
    for (auto& v : y) {
      a = rho * a + sigma * std::sqrt(1 - rho * rho) * u(g);
      v = 1e-6 * std::round((v + a) / 1e-6);
    }
    const SensorNoise m = sensor_noise(y, 1 / h);
    EXPECT_TRUE(m.coloured) << rho;
    EXPECT_NEAR(m.rho, rho, 0.1) << rho;
    EXPECT_NEAR(m.std(), sigma, 0.2 * sigma) << rho;
    // The white-noise difference estimate misses most of it.
    EXPECT_LT(difference_noise_std(y), 0.8 * sigma) << rho;
  }
  const auto w = smooth_plus_noise(6000, 1e-3, 2e-5, 1e-6, 2);
  const SensorNoise m = sensor_noise(w, 1000);
  EXPECT_FALSE(m.coloured);
  EXPECT_NEAR(m.std(), 2e-5, 0.1 * 2e-5);
}

// The residual tests: white noise stays inside the 99 % band at nearly
// every lag; a residual that contains the input 7 samples back peaks at
// lag +7 of the independence test.
TEST(ResidualTests, WhitenessBandAndTheLagOfAMissingInput) {
  std::mt19937_64 g(12);
  std::normal_distribution<double> u(0, 1);
  const std::size_t n = 5000;
  std::vector<double> e(n), in(n), r(n);
  for (std::size_t i = 0; i < n; ++i) {
    e[i] = u(g);
    in[i] = u(g);
  }
  for (std::size_t i = 0; i < n; ++i) r[i] = e[i] + (i >= 7 ? 0.3 * in[i - 7] : 0.0);
  const auto w = whiteness_test(e, 25);
  EXPECT_EQ(w.values.size(), 25u);
  EXPECT_NEAR(w.bound99, 2.576 / std::sqrt(5000.0), 1e-12);
  EXPECT_LE(w.outside, 2);
  const auto clean = independence_test(e, in, 25, "u");
  EXPECT_EQ(clean.values.size(), 51u);
  EXPECT_EQ(clean.min_lag, -25);
  EXPECT_LE(clean.outside, 2);
  const auto t = independence_test(r, in, 25, "u");
  EXPECT_EQ(t.peak_lag, 7);
  EXPECT_GT(std::abs(t.peak), 5 * t.bound99);
  EXPECT_EQ(t.input, "u");
}

}  // namespace
}  // namespace qcar::diagnose
