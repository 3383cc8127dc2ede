#pragma once
// The catalogue of candidate effects a diagnosis may name.
//
// Each candidate is an extension of the nominal model with its own
// parameters, mapped onto config::Params (so the extended model is a
// parameter file `qcar simulate` and `qcar run` accept). Parameters are
// fitted in a scaled variable z (Ceres works on z):
//   Log:    value = x0 exp(z)      (positive parameters)
//   Linear: value = x0 + scale z   (signed, or starting at 0)
// x0 is the baseline model's value (or 0 for an effect that is off), scale
// comes from the data (sample step, travel, command range), so nothing here
// carries a physical value of its own.

#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "qcar/config/params.h"
#include "qcar/plant/rig.h"

namespace qcar::diagnose {

enum class ParamKind { Log, Linear };

struct ParamSpec {
  std::string name;   ///< key in the JSON `params` of a cause
  std::string unit;
  ParamKind kind = ParamKind::Log;
  double x0 = 0;      ///< baseline value (z = 0)
  double scale = 1;   ///< Linear only
  double z_lo = -5, z_hi = 5;
  /// Physically plausible values [value units]: a fit outside them (or at a
  /// bound of z) means the form absorbs something else, and is never
  /// presented as a finding (issue 13, class 6).
  double plausible_lo = -std::numeric_limits<double>::infinity();
  double plausible_hi = std::numeric_limits<double>::infinity();
  /// The upper bound of z is a physical limit the form reaches, not a value
  /// beyond any rig: a Stribeck speed at it is friction without velocity
  /// weakening (a Coulomb level), and a fit there is plausible.
  bool upper_bound_is_a_limit = false;
  double value(double z) const;
  /// value(z) is plausible and z is not at a bound.
  bool plausible(double z) const;
};

/// Sizes of the data that set the scales of some parameters.
struct DataScales {
  double step = 1e-3;        ///< sample step [s]
  double max_travel = 0;     ///< max |Xw - Xb| measured [m]
  double max_ua = 0;         ///< max |ua| [V]
  double max_fhyd = 0;       ///< max |Fhyd| (measured, else simulated) [N]
  double max_xs = 0;         ///< max |xs| (measured, else simulated) [m]
};

struct Candidate {
  std::string name;         ///< catalogue name (JSON `name`)
  std::string description;  ///< one line, for the report
  std::vector<ParamSpec> params;
  /// Writes the effect with the given parameter values into p.
  std::function<void(config::Params& p, const std::vector<double>& values)> apply;
  /// Starting points (z vectors) scanned before the local fit.
  std::vector<std::vector<double>> starts;
  /// Degrees of freedom in the significance test (>= 1; a switch counts 1).
  int dof() const { return params.empty() ? 1 : static_cast<int>(params.size()); }
};

/// The candidates that apply to `mode`, built around `baseline`.
std::vector<Candidate> catalogue(const config::Params& baseline, plant::Mode mode, const DataScales& scales);

/// Every catalogue name (both rigs), for documentation and tests.
std::vector<std::string> catalogue_names();

}  // namespace qcar::diagnose
