#pragma once
// Internal: the ISO 8608 road source (see road.h).
#include <cstddef>
#include <cstdint>
#include <vector>

#include "qcar/road/road.h"

namespace qcar::road {

/// Sum of sines of eq. 6 at a fixed rate, by phasor recurrence: each tone's
/// phasor z_n = exp(i (n w0 t_k - phi_n)) is rotated by exp(i n w0 / rate)
/// per sample, and recomputed directly every `kResync` samples so that the
/// rounding drift stays ~1e-13.
class IsoRoadSource final : public RoadSource {
 public:
  static constexpr std::uint64_t kResync = 1024;

  IsoRoadSource(const IsoTones& tones, double rate, double duration);
  RoadSample next() override;
  double rate() const override { return rate_; }
  double duration() const override { return duration_; }

 private:
  void resync(std::uint64_t k);

  static constexpr std::size_t kLanes = 4;  ///< independent partial sums (fixed order: deterministic)

  double rate_, duration_, w0_;
  std::uint64_t k_ = 0;
  std::size_t N_ = 0;            ///< tones; the arrays are padded to a multiple of kLanes
  std::vector<double> phi_;      ///< phi_n
  std::vector<double> A_;        ///< A_n            (xr = sum A_n Im z_n); 0 in the padding
  std::vector<double> Aw_;       ///< A_n n w0       (vr = sum A_n n w0 Re z_n)
  std::vector<double> cr_, ci_;  ///< exp(i n w0 / rate)
  std::vector<double> zr_, zi_;  ///< z_n
};

/// sin(n w0 t - phi_n) argument used by the direct evaluation (shared with resync).
inline double iso_tone_angle(double n, double w0, double t, double phi) { return n * w0 * t - phi; }

}  // namespace qcar::road
