// Step/ramp road of the rig (paper section 2.1): demand -> first-order
// filter -> PI-controlled road actuator.
//
//   Xf' = (Xrd - Xf) / tau_f        first-order (digital) filter
//   I'  = Xf - Xr                   PI integrator state
//   Xr' = Kp (Xf - Xr) + Ki I       velocity-source road ram under PI control
//
// Xrd(t) is piecewise linear (profile segments), so the 3-state linear system
// is integrated exactly from sample to sample: the demand and its slope are
// appended as two more states (u' = d, d' = 0) and the 5x5 augmented system
// is propagated with its matrix exponential, split at the profile's breakpoints.
#include "step_road.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>
#include <unsupported/Eigen/MatrixFunctions>

namespace qcar::road {

DemandPieces::DemandPieces(const config::StepRoad& step) {
  pieces_.push_back({0.0, 0.0, 0.0});  // the demand is 0 before the first segment
  double last = 0.0;
  for (const auto& seg : step.profile) {
    if (!(seg.time >= 0) || seg.time < last || !std::isfinite(seg.time))
      throw std::invalid_argument(fmt::format(
          "step road: profile segment times must be finite, >= 0 and non-decreasing (got {})", seg.time));
    if (!(seg.ramp >= 0) || !std::isfinite(seg.ramp))
      throw std::invalid_argument(fmt::format("step road: profile ramp must be >= 0 (got {})", seg.ramp));
    last = seg.time;
    const double from = value(seg.time);
    const double to = seg.level * step.amplitude;  // levels are in units of the amplitude
    // A new segment overrides whatever the previous one still had planned.
    pieces_.erase(std::remove_if(pieces_.begin(), pieces_.end(),
                                 [&](const Piece& p) { return p.s >= seg.time; }),
                  pieces_.end());
    if (seg.ramp > 0) {
      pieces_.push_back({seg.time, from, (to - from) / seg.ramp});  // linear ramp
      pieces_.push_back({seg.time + seg.ramp, to, 0.0});            // then held
    } else {
      pieces_.push_back({seg.time, to, 0.0});                       // a step
    }
  }
}

std::size_t DemandPieces::index(double t) const {
  // Last piece with s <= t (piece 0 also covers t < 0).
  std::size_t i = 0;
  while (i + 1 < pieces_.size() && pieces_[i + 1].s <= t) ++i;
  return i;
}

double DemandPieces::value(double t) const {
  const Piece& p = pieces_[index(t)];
  return p.c + p.d * (t - p.s);
}

double step_demand(const config::StepRoad& step, double t) { return DemandPieces(step).value(t); }

namespace {

// Augmented state z = [Xf, I, Xr, u, d]: z' = M z.
Eigen::Matrix<double, 5, 5> augmented_matrix(const config::StepRoad& s) {
  const double tau = s.filter_time_constant, Kp = s.pi_proportional, Ki = s.pi_integral;
  Eigen::Matrix<double, 5, 5> M = Eigen::Matrix<double, 5, 5>::Zero();
  M(0, 0) = -1.0 / tau;  M(0, 3) = 1.0 / tau;     // Xf' = (u - Xf) / tau_f
  M(1, 0) = 1.0;         M(1, 2) = -1.0;          // I'  = Xf - Xr
  M(2, 0) = Kp;          M(2, 1) = Ki; M(2, 2) = -Kp;  // Xr' = Kp (Xf - Xr) + Ki I
  M(3, 4) = 1.0;                                  // u'  = d (piecewise-linear demand)
  return M;
}

}  // namespace

StepRoadSource::StepRoadSource(const config::StepRoad& step, double rate)
    : step_(step), demand_(step), rate_(rate) {
  if (!(step.filter_time_constant > 0) || !(step.pi_proportional >= 0) || !(step.pi_integral >= 0))
    throw std::invalid_argument("step road: filter_time_constant must be > 0 and Kp, Ki >= 0");
  M_ = augmented_matrix(step);
  Phi_h_ = (M_ * (1.0 / rate_)).exp();
}

void StepRoadSource::advance(double a, double b) {
  Eigen::Matrix<double, 5, 1> z;
  z << x_[0], x_[1], x_[2], 0.0, 0.0;
  double t = a;
  std::size_t i = demand_.index(a);
  const auto& pieces = demand_.pieces();
  while (t < b) {
    // The current piece runs until the next breakpoint or the end of the interval.
    const double end = (i + 1 < pieces.size()) ? std::min(b, pieces[i + 1].s) : b;
    z(3) = pieces[i].c + pieces[i].d * (t - pieces[i].s);
    z(4) = pieces[i].d;
    if (t == a && end == b)
      z = Phi_h_ * z;  // the usual case: no breakpoint inside the sample interval
    else if (end > t)
      z = (M_ * (end - t)).exp() * z;
    t = end;
    if (i + 1 < pieces.size() && pieces[i + 1].s <= t) ++i;
  }
  x_ = {z(0), z(1), z(2)};
}

RoadSample StepRoadSource::next() {
  const double t = static_cast<double>(k_) / rate_;
  // vr = Xr' from the PI law.
  const double vr = step_.pi_proportional * (x_[0] - x_[2]) + step_.pi_integral * x_[1];
  RoadSample s{k_, t, x_[2], vr};
  advance(t, static_cast<double>(k_ + 1) / rate_);
  ++k_;
  return s;
}

}  // namespace qcar::road
