#pragma once
// Internal: the step road source (see road.h).
#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Dense>

#include "qcar/road/road.h"

namespace qcar::road {

/// The piecewise-linear demand Xrd(t) = c_j + d_j (t - s_j) on [s_j, s_{j+1}).
class DemandPieces {
 public:
  struct Piece {
    double s, c, d;
  };
  explicit DemandPieces(const config::StepRoad& step);
  double value(double t) const;
  std::size_t index(double t) const;
  const std::vector<Piece>& pieces() const { return pieces_; }

 private:
  std::vector<Piece> pieces_;
};

class StepRoadSource final : public RoadSource {
 public:
  StepRoadSource(const config::StepRoad& step, double rate);
  RoadSample next() override;
  double rate() const override { return rate_; }
  double duration() const override { return step_.duration; }

 private:
  void advance(double a, double b);

  config::StepRoad step_;
  DemandPieces demand_;
  double rate_;
  std::uint64_t k_ = 0;
  std::array<double, 3> x_{0.0, 0.0, 0.0};  ///< [Xf, I, Xr], at rest
  Eigen::Matrix<double, 5, 5> M_;
  Eigen::Matrix<double, 5, 5> Phi_h_;       ///< exp(M / rate)
};

}  // namespace qcar::road
