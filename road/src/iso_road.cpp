// ISO 8608 random road by sine superposition (paper eqs. 1-6, convention 7).
//
//   Phi(Omega) = Phi0 (Omega1/Omega0)^-w   0 <= Omega <= Omega1      (eq. 2)
//              = Phi0 (Omega/Omega0)^-w    Omega1 <= Omega <= OmegaN
//              = 0                         OmegaN < Omega
//   Omega0 = 1 rad/m (the reference spatial frequency of Table I)
//   A_n = sqrt(Phi(Omega_n) dOmega / pi), Omega_n = n dOmega         (eq. 4)
//     option one_sided_amplitude: A_n = sqrt(2 Phi(Omega_n) dOmega)
//   dOmega = (OmegaN - Omega1) / (N - 1)
//   Xr(t) = sum_{n=1..N} A_n sin(n w0 t - phi_n), w0 = v dOmega      (eq. 6)
//   Xr'(t) = sum A_n n w0 cos(n w0 t - phi_n)
#include "iso_road.h"

#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>

#include <fmt/format.h>

namespace qcar::road {

double iso_psd(const config::IsoRoad& iso, char road_class, double omega) {
  const auto it = iso.reference_psd.find(road_class);
  if (it == iso.reference_psd.end())
    throw std::invalid_argument(
        fmt::format("iso_psd: road class '{}' has no reference_psd in [road.iso8608]", road_class));
  if (!(omega >= 0))
    throw std::invalid_argument(fmt::format("iso_psd: spatial frequency {} rad/m is negative", omega));
  constexpr double Omega0 = 1.0;  // [rad/m] reference spatial frequency (ISO 8608, Table I)
  const double Phi0 = it->second;
  if (omega <= iso.omega_low) return Phi0 * std::pow(iso.omega_low / Omega0, -iso.waviness);  // eq. 2
  if (omega <= iso.omega_high) return Phi0 * std::pow(omega / Omega0, -iso.waviness);        // eq. 2
  return 0.0;                                                                                 // eq. 2
}

double IsoTones::mean_square() const {
  double s = 0;
  for (double a : amplitude) s += 0.5 * a * a;
  return s;
}

IsoTones iso_tones(const RoadSpec& spec, const config::IsoRoad& iso) {
  if (spec.kind != RoadSpec::Kind::Iso)
    throw std::invalid_argument(fmt::format("iso_tones: road \"{}\" is not an ISO road", spec.to_string()));
  if (iso.n_waves < 2) throw std::invalid_argument("iso_tones: [road.iso8608] n_waves must be >= 2");
  if (!(iso.omega_high > iso.omega_low) || !(iso.omega_low > 0))
    throw std::invalid_argument("iso_tones: [road.iso8608] needs 0 < omega_low < omega_high");
  if (!(spec.speed_kmh > 0) || !std::isfinite(spec.speed_kmh))
    throw std::invalid_argument(fmt::format("iso_tones: speed {} km/h must be > 0", spec.speed_kmh));

  IsoTones t;
  const int N = iso.n_waves;
  t.d_omega = (iso.omega_high - iso.omega_low) / (N - 1);  // dOmega (eq. 4)
  t.v = spec.speed_kmh / 3.6;                              // [km/h] -> [m/s]
  t.w0 = t.v * t.d_omega;                                  // eq. 6: w0 = v dOmega
  t.amplitude.resize(N);
  t.phase.resize(N);
  std::mt19937_64 gen(spec.seed);
  constexpr double two_pi = 2.0 * std::numbers::pi;
  for (int n = 1; n <= N; ++n) {
    const double Omega_n = n * t.d_omega;  // convention 7: Omega_n = n dOmega
    const double Phi = iso_psd(iso, spec.iso_class, Omega_n);
    t.amplitude[n - 1] = iso.one_sided_amplitude ? std::sqrt(2.0 * Phi * t.d_omega)
                                                 : std::sqrt(Phi * t.d_omega / std::numbers::pi);  // eq. 4
    // Uniform [0, 1) from the top 53 bits: portable across standard libraries.
    const double u = static_cast<double>(gen() >> 11) * 0x1.0p-53;
    t.phase[n - 1] = two_pi * u;  // phi_n uniform in [0, 2 pi)
  }
  return t;
}

IsoRoadSource::IsoRoadSource(const IsoTones& tones, double rate, double duration)
    : rate_(rate), duration_(duration), w0_(tones.w0), N_(tones.amplitude.size()) {
  const std::size_t M = (N_ + kLanes - 1) / kLanes * kLanes;
  phi_.assign(M, 0.0);
  A_.assign(M, 0.0);
  Aw_.assign(M, 0.0);
  cr_.assign(M, 1.0);
  ci_.assign(M, 0.0);
  zr_.assign(M, 1.0);
  zi_.assign(M, 0.0);
  for (std::size_t i = 0; i < N_; ++i) {
    const double n = static_cast<double>(i + 1);
    phi_[i] = tones.phase[i];
    A_[i] = tones.amplitude[i];
    Aw_[i] = tones.amplitude[i] * n * w0_;
    const double step = n * (w0_ / rate_);  // rotation per sample: n w0 h
    cr_[i] = std::cos(step);
    ci_[i] = std::sin(step);
  }
}

void IsoRoadSource::resync(std::uint64_t k) {
  const double t = static_cast<double>(k) / rate_;
  for (std::size_t i = 0; i < N_; ++i) {
    const double th = iso_tone_angle(static_cast<double>(i + 1), w0_, t, phi_[i]);
    zr_[i] = std::cos(th);
    zi_[i] = std::sin(th);
  }
}

RoadSample IsoRoadSource::next() {
  if (k_ % kResync == 0) resync(k_);
  // One pass: accumulate eq. 6 and its derivative from z_n, then rotate
  // z_n <- z_n exp(i n w0 h). kLanes independent partial sums let the
  // compiler vectorise; their order is fixed, so runs are bit-identical.
  double ax[kLanes] = {}, av[kLanes] = {};
  const std::size_t M = A_.size();
  double* __restrict zr = zr_.data();
  double* __restrict zi = zi_.data();
  const double* __restrict A = A_.data();
  const double* __restrict Aw = Aw_.data();
  const double* __restrict cr = cr_.data();
  const double* __restrict ci = ci_.data();
  for (std::size_t i = 0; i < M; i += kLanes) {
    for (std::size_t j = 0; j < kLanes; ++j) {
      const double r = zr[i + j], m = zi[i + j];
      ax[j] += A[i + j] * m;   // eq. 6: A_n sin(n w0 t - phi_n)
      av[j] += Aw[i + j] * r;  //        A_n n w0 cos(n w0 t - phi_n)
      zr[i + j] = r * cr[i + j] - m * ci[i + j];
      zi[i + j] = r * ci[i + j] + m * cr[i + j];
    }
  }
  RoadSample s;
  s.index = k_;
  s.t = static_cast<double>(k_) / rate_;
  s.xr = (ax[0] + ax[1]) + (ax[2] + ax[3]);
  s.vr = (av[0] + av[1]) + (av[2] + av[3]);
  ++k_;
  return s;
}

}  // namespace qcar::road
