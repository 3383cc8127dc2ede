#pragma once
// Grey-box fitting of candidate effects with Ceres Solver.
//
// The residual is measured - simulated over the training rows, each channel
// divided by its noise floor, the simulation being the ODE model itself
// (plant::Rig) driven by the measured inputs. Derivatives are forward
// differences in the scaled variable z (catalogue.h); the k + 1 simulations
// of one Jacobian run in parallel on `threads` threads. Bounds on z keep
// every parameter physical.

#include <cstddef>
#include <string>
#include <vector>

#include "qcar/config/params.h"
#include "qcar/diagnose/catalogue.h"
#include "qcar/diagnose/replay.h"
#include "qcar/diagnose/stats.h"

namespace qcar::diagnose {

/// A combination of candidates fitted together: parameters concatenated.
struct Extension {
  std::vector<const Candidate*> effects;
  std::vector<ParamSpec> specs() const;
  /// base with every effect applied at values(z).
  config::Params apply(const config::Params& base, const std::vector<double>& z) const;
  std::vector<double> values(const std::vector<double>& z) const;
  std::vector<std::string> names() const;
};

/// What the fit compares against.
struct FitData {
  const ReplayInput* input = nullptr;
  std::vector<Channel> channels;
  std::vector<const std::vector<double>*> measured;  ///< per channel
  std::vector<double> sigma;                         ///< noise floor per channel
  /// Noise model per channel (stats.h): every residual is prewhitened by it
  /// and divided by its innovation standard deviation before it is squared.
  /// Empty = white at `sigma`.
  std::vector<ArModel> noise;
  std::size_t train_rows = 0;
  /// Integrator-step budget of one training simulation (0 = none); a trial
  /// point over it counts as a failed evaluation (Ceres shrinks its step).
  long max_steps = 0;
};

struct FitOptions {
  int threads = 2;
  int max_iterations = 15;
  /// Forward-difference step in z (1 % in a log parameter). Smaller steps
  /// see the residual's rounding by stick/slip event timing instead of its
  /// slope: at 3e-3 the friction fit stalled at 1.3x the noise floor on 20 s
  /// of 1 kHz data, at 1e-2 it reaches the floor in 12 iterations.
  double fd_step = 1e-2;
  double function_tolerance = 1e-5;
  double parameter_tolerance = 1e-4;
  /// Integrator tolerance while fitting (coarser than the final evaluation);
  /// 0 keeps the parameter set's.
  double rtol = 1e-5;
};

struct FitResult {
  std::vector<double> z;
  std::vector<double> values;
  /// Standard error of each value, from the Gauss-Newton covariance at the
  /// optimum, s^2 (J^T J)^-1 with s^2 = train_cost / (rows - parameters),
  /// mapped to the value by the delta method. Infinite for a value the data
  /// do not determine (its direction of J^T J is numerically singular). It
  /// treats the residual as white, so it is a lower bound when it is not.
  std::vector<double> std_errors;
  double train_cost = 0;     ///< sum of squared normalised residuals over the training rows
  int iterations = 0;
  long simulations = 0;
  bool ok = false;           ///< false if every simulation failed
  std::string message;
};

/// Normalised (prewhitened) residuals of channel c of a trace over rows [begin, end).
std::vector<double> normalised_residual(const Trace& tr, const FitData& d, std::size_t c, std::size_t begin,
                                        std::size_t end);
/// Sum of squared normalised (prewhitened) residuals of a trace over rows [begin, end), per channel.
std::vector<double> weighted_ssr(const Trace& tr, const FitData& d, std::size_t begin, std::size_t end);

/// Scans `starts` (each a full z vector; empty = only z0), then runs
/// Levenberg-Marquardt from the best start.
FitResult fit_extension(const config::Params& base, const Extension& ext, const FitData& data,
                        const std::vector<std::vector<double>>& starts, const FitOptions& opt);

/// Runs fn(i) for i in [0, n) on up to `threads` threads.
void parallel_for(std::size_t n, int threads, const std::function<void(std::size_t)>& fn);

}  // namespace qcar::diagnose
