// ISO 8608 road (eqs. 2-6): PSD, tones, determinism, phasor recurrence vs
// direct evaluation, RMS vs closed form, Welch spectrum vs eq. 2.
#include <cmath>
#include <complex>
#include <cstdint>
#include <numbers>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <unsupported/Eigen/FFT>

#include "qcar/config/load.h"
#include "qcar/road/road.h"

namespace {

using qcar::road::RoadSample;
using qcar::road::RoadSpec;
constexpr double pi = std::numbers::pi;

std::vector<RoadSample> run(const std::string& spec, const qcar::config::Params& p, double rate, std::size_t n) {
  auto road = qcar::road::make_road(RoadSpec::parse(spec), p, rate);
  std::vector<RoadSample> out;
  out.reserve(n);
  for (std::size_t k = 0; k < n; ++k) out.push_back(road->next());
  return out;
}

TEST(IsoRoad, PsdFollowsEq2) {
  const auto iso = qcar::config::reference_params().iso_road;
  const double Phi0 = iso.reference_psd.at('D');
  EXPECT_DOUBLE_EQ(qcar::road::iso_psd(iso, 'D', 1.0), Phi0);                 // Omega0 = 1 rad/m
  EXPECT_DOUBLE_EQ(qcar::road::iso_psd(iso, 'D', 2.0), Phi0 / 4.0);           // w = 2
  const double flat = Phi0 / (iso.omega_low * iso.omega_low);
  EXPECT_DOUBLE_EQ(qcar::road::iso_psd(iso, 'D', 0.0), flat);                 // flat below Omega1
  EXPECT_DOUBLE_EQ(qcar::road::iso_psd(iso, 'D', iso.omega_low / 2), flat);
  EXPECT_NEAR(qcar::road::iso_psd(iso, 'D', iso.omega_low), flat, 1e-12 * flat);  // continuous
  EXPECT_EQ(qcar::road::iso_psd(iso, 'D', iso.omega_high * 1.001), 0.0);      // none above OmegaN
  EXPECT_DOUBLE_EQ(qcar::road::iso_psd(iso, 'A', 1.0) * 64, qcar::road::iso_psd(iso, 'D', 1.0));
  EXPECT_THROW(qcar::road::iso_psd(iso, 'Z', 1.0), std::invalid_argument);
  EXPECT_THROW(qcar::road::iso_psd(iso, 'D', -1.0), std::invalid_argument);
}

TEST(IsoRoad, TonesFollowEq4AndPortablePhases) {
  const auto iso = qcar::config::reference_params().iso_road;
  const auto t = qcar::road::iso_tones(RoadSpec::parse("iso:C:100:42"), iso);
  const int N = iso.n_waves;
  ASSERT_EQ(static_cast<int>(t.amplitude.size()), N);
  const double dO = (iso.omega_high - iso.omega_low) / (N - 1);
  EXPECT_DOUBLE_EQ(t.d_omega, dO);
  EXPECT_DOUBLE_EQ(t.v, 100.0 / 3.6);
  EXPECT_DOUBLE_EQ(t.w0, 100.0 / 3.6 * dO);
  const double Phi0 = iso.reference_psd.at('C');
  // n = 1 is on the flat part, n = 500 on the Omega^-2 part (convention 7: Omega_n = n dOmega).
  EXPECT_NEAR(t.amplitude[0], std::sqrt(Phi0 / std::pow(iso.omega_low, 2) * dO / pi), 1e-15);
  EXPECT_NEAR(t.amplitude[499], std::sqrt(Phi0 * std::pow(500 * dO, -2) * dO / pi), 1e-15);
  std::mt19937_64 g(42);
  for (int n = 0; n < 3; ++n) EXPECT_EQ(t.phase[n], 2 * pi * (static_cast<double>(g() >> 11) / 9007199254740992.0));
  for (double ph : t.phase) {
    EXPECT_GE(ph, 0.0);
    EXPECT_LT(ph, 2 * pi);
  }
  auto one = iso;
  one.one_sided_amplitude = true;
  const auto t1 = qcar::road::iso_tones(RoadSpec::parse("iso:C:100:42"), one);
  EXPECT_NEAR(t1.amplitude[10], std::sqrt(2 * pi) * t.amplitude[10], 1e-15);
}

TEST(IsoRoad, DeterministicForASeedDifferentAcrossSeeds) {
  const auto p = qcar::config::reference_params();
  const auto a = run("iso:D:100:7", p, 1000.0, 3000);
  const auto b = run("iso:D:100:7", p, 1000.0, 3000);
  const auto c = run("iso:D:100:8", p, 1000.0, 3000);
  double diff = 0;
  for (std::size_t k = 0; k < a.size(); ++k) {
    ASSERT_EQ(a[k].xr, b[k].xr) << k;
    ASSERT_EQ(a[k].vr, b[k].vr) << k;
    diff = std::max(diff, std::abs(a[k].xr - c[k].xr));
  }
  EXPECT_GT(diff, 1e-3);
  auto road = qcar::road::make_road(RoadSpec::parse("iso:D:100:7"), p, 1000.0);
  EXPECT_DOUBLE_EQ(road->duration(), p.iso_road.duration);
}

TEST(IsoRoad, PhasorRecurrenceEqualsDirectSum) {
  const auto p = qcar::config::reference_params();
  const double rate = 1000.0;
  const auto tones = qcar::road::iso_tones(RoadSpec::parse("iso:E:150:3"), p.iso_road);
  const std::size_t n = 120000;  // 2 min of road, > 100 resynchronisations
  const auto xs = run("iso:E:150:3", p, rate, n);
  double ex = 0, ev = 0, scale_v = 0;
  for (std::size_t k = 0; k < n; k += (k % 1024 > 1000 ? 1 : 97)) {  // densely just before each resync
    const double t = k / rate;
    double x = 0, v = 0;
    for (std::size_t i = 0; i < tones.amplitude.size(); ++i) {
      const double nn = static_cast<double>(i + 1);
      const double th = nn * tones.w0 * t - tones.phase[i];  // eq. 6
      x += tones.amplitude[i] * std::sin(th);
      v += tones.amplitude[i] * nn * tones.w0 * std::cos(th);
    }
    ex = std::max(ex, std::abs(x - xs[k].xr));
    ev = std::max(ev, std::abs(v - xs[k].vr));
    scale_v = std::max(scale_v, std::abs(v));
  }
  EXPECT_LT(ex, 1e-10);
  EXPECT_LT(ev, 1e-10);
  EXPECT_GT(scale_v, 0.1);
}

TEST(IsoRoad, RmsMatchesClosedFormAndScalesWithSpeed) {
  const auto p = qcar::config::reference_params();
  const double rate = 1000.0;
  const auto tones = qcar::road::iso_tones(RoadSpec::parse("iso:D:100:11"), p.iso_road);
  const double T0 = 2 * pi / tones.w0;                               // period of eq. 6
  const auto n = static_cast<std::size_t>(std::llround(5 * T0 * rate));  // 5 whole periods
  auto rms = [&](const std::string& spec) {
    const auto xs = run(spec, p, rate, n);
    double sx = 0, sv = 0;
    for (const auto& s : xs) {
      sx += s.xr * s.xr;
      sv += s.vr * s.vr;
    }
    return std::pair{std::sqrt(sx / n), std::sqrt(sv / n)};
  };
  const auto [x100, v100] = rms("iso:D:100:11");
  EXPECT_NEAR(x100, std::sqrt(tones.mean_square()), 0.001 * x100);  // sum A_n^2 / 2
  double msv = 0;
  for (std::size_t i = 0; i < tones.amplitude.size(); ++i)
    msv += 0.5 * std::pow(tones.amplitude[i] * (i + 1) * tones.w0, 2);
  EXPECT_NEAR(v100, std::sqrt(msv), 0.001 * v100);
  // Same seed at 50 km/h: the same spatial profile, travelled half as fast.
  // Over the same number of samples it covers 2.5 periods: the displacement
  // RMS is the same, the velocity RMS halves.
  const auto [x50, v50] = rms("iso:D:50:11");
  EXPECT_NEAR(x50, x100, 0.01 * x100);
  EXPECT_NEAR(v50, v100 / 2, 0.01 * v100);
}

// Welch PSD (Hann, 50 % overlap), one-sided [m^2/Hz].
std::vector<double> welch(const std::vector<double>& x, std::size_t L, double fs) {
  std::vector<double> w(L), psd(L / 2 + 1, 0.0);
  double U = 0;
  for (std::size_t i = 0; i < L; ++i) {
    w[i] = 0.5 - 0.5 * std::cos(2 * pi * i / L);
    U += w[i] * w[i];
  }
  Eigen::FFT<double> fft;
  std::vector<double> seg(L);
  std::vector<std::complex<double>> X;
  int count = 0;
  for (std::size_t start = 0; start + L <= x.size(); start += L / 2, ++count) {
    for (std::size_t i = 0; i < L; ++i) seg[i] = x[start + i] * w[i];
    fft.fwd(X, seg);
    for (std::size_t j = 0; j <= L / 2; ++j) psd[j] += std::norm(X[j]) * ((j == 0 || j == L / 2) ? 1 : 2) / (fs * U);
  }
  for (double& v : psd) v /= count;
  return psd;
}

TEST(IsoRoad, SpectrumFollowsEq2InTheBand) {
  const auto p = qcar::config::reference_params();
  const double fs = 1000.0;
  const std::size_t L = 1 << 16, n = 1 << 18;  // 7 segments of 65.5 s
  for (const char* spec : {"iso:D:100:5", "iso:B:50:9"}) {
    const auto rs = RoadSpec::parse(spec);
    const auto tones = qcar::road::iso_tones(rs, p.iso_road);
    const auto xs = run(spec, p, fs, n);
    std::vector<double> x(n);
    for (std::size_t k = 0; k < n; ++k) x[k] = xs[k].xr;
    const auto psd = welch(x, L, fs);
    const double df = fs / L, f0 = tones.w0 / (2 * pi);
    // Temporal one-sided PSD of eq. 4's amplitudes: S(f) = Phi(2 pi f / v) / v.
    auto theory = [&](double fa, double fb) {
      const int m = 4000;
      double s = 0;
      for (int i = 0; i < m; ++i) {
        const double f = fa + (i + 0.5) * (fb - fa) / m;
        s += qcar::road::iso_psd(p.iso_road, rs.iso_class, 2 * pi * f / tones.v) / tones.v;
      }
      return s * (fb - fa) / m;
    };
    // Octave bands of tone index, edges half-way between tones.
    for (int lo = 4; lo < p.iso_road.n_waves; lo *= 2) {
      const int hi = std::min(2 * lo - 1, p.iso_road.n_waves);
      const double fa = (lo - 0.5) * f0, fb = (hi + 0.5) * f0;
      double measured = 0;
      for (std::size_t j = 0; j < psd.size(); ++j) {
        const double f = j * df;
        if (f >= fa && f < fb) measured += psd[j] * df;
      }
      const double expected = theory(fa, fb);
      EXPECT_NEAR(measured / expected, 1.0, 0.03) << spec << " tones " << lo << ".." << hi << " ["
                                                   << fa << ", " << fb << "] Hz";
    }
  }
}

}  // namespace
