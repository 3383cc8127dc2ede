#pragma once
// Road inputs of the rig (paper section 2).
//
//  * Step/ramp (section 2.1): a demand Xrd of +-amplitude (profile segments)
//    passes a first-order filter and is tracked by the PI-controlled road
//    actuator (a velocity-source hydraulic ram):
//       Xf'  = (Xrd - Xf) / tau_f
//       I'   = Xf - Xr
//       Xr'  = Kp (Xf - Xr) + Ki I
//  * ISO 8608 random road (eqs. 1-6): sine superposition
//       Xr(t) = sum_{n=1..N} A_n sin(n w0 t - phi_n),  w0 = v dOmega     (eq. 6)
//       A_n = sqrt(Phi(Omega_n) dOmega / pi), Omega_n = n dOmega        (eq. 4, convention 7)
//       dOmega = (OmegaN - Omega1) / (N - 1)
//       Phi(Omega) = Phi0 Omega1^-w         for Omega <= Omega1          (eq. 2)
//                  = Phi0 (Omega/Omega0)^-w for Omega1 <= Omega <= OmegaN
//                  = 0                      above OmegaN
//    phases uniform in [0, 2 pi) from a seeded generator: same seed, same road.
//
// A RoadSource emits samples at a fixed rate, sequentially from t = 0:
// sample k is at t = k / rate. The plant interpolates between consecutive
// samples with a cubic Hermite through (xr, vr) at both ends.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "qcar/config/params.h"

namespace qcar::road {

struct RoadSample {
  std::uint64_t index = 0;
  double t = 0;    ///< [s]
  double xr = 0;   ///< displacement [m]
  double vr = 0;   ///< velocity [m/s]
};

/// What road to generate: "step" or "iso:CLASS:KMH[:SEED]" (e.g. iso:D:100:7).
struct RoadSpec {
  enum class Kind { Step, Iso } kind = Kind::Step;
  char iso_class = 'D';
  double speed_kmh = 100.0;
  std::uint64_t seed = 1;

  static RoadSpec parse(const std::string& text);  // throws std::invalid_argument naming the text
  std::string to_string() const;
};

class RoadSource {
 public:
  virtual ~RoadSource() = default;
  /// The next sample (index 0 at t = 0, then every 1/rate seconds).
  virtual RoadSample next() = 0;
  /// Sample rate [Hz].
  virtual double rate() const = 0;
  /// The scenario's natural duration [s] (step profile or ISO duration).
  virtual double duration() const = 0;
};

std::unique_ptr<RoadSource> make_road(const RoadSpec& spec, const config::Params& params, double rate);

/// Eq. 2: the ISO 8608 displacement PSD [m^3] at spatial frequency Omega [rad/m].
double iso_psd(const config::IsoRoad& iso, char road_class, double omega);

/// The demand Xrd(t) of the step profile [m] (before the filter).
double step_demand(const config::StepRoad& step, double t);

/// The tones of an ISO 8608 road (eqs. 4 and 6): Xr(t) = sum_n A_n sin(n w0 t - phi_n).
struct IsoTones {
  double d_omega = 0;            ///< dOmega [rad/m]
  double v = 0;                  ///< speed [m/s]
  double w0 = 0;                 ///< v dOmega [rad/s]
  std::vector<double> amplitude; ///< A_1..A_N [m]
  std::vector<double> phase;     ///< phi_1..phi_N [rad], uniform in [0, 2 pi)
  /// Closed-form mean square of Xr: sum A_n^2 / 2 [m^2].
  double mean_square() const;
};

/// The tones the ISO road source of `spec` sums (spec.kind must be Iso).
/// Phases: phi_n = 2 pi u_n, u_n = (x_n >> 11) 2^-53, x_n the n-th draw of
/// std::mt19937_64(seed) - portable, no std::uniform_real_distribution.
IsoTones iso_tones(const RoadSpec& spec, const config::IsoRoad& iso);

}  // namespace qcar::road
