// Control laws (see law.h).
#include "qcar/controller/law.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "qcar/controller/pole_assignment.h"

namespace qcar::controller {

PoleAssignmentLaw::PoleAssignmentLaw(const std::array<double, 5>& K, double limit) : K_(K), limit_(limit) {
  if (!(limit > 0) || std::isnan(limit))
    throw std::invalid_argument(fmt::format("PoleAssignmentLaw: command limit {} V must be > 0", limit));
  for (double k : K)
    if (!std::isfinite(k)) throw std::invalid_argument("PoleAssignmentLaw: gains must be finite");
}

Command PoleAssignmentLaw::update(const Measurement& m) {
  // x = [Xb', Xw', Fhyd, Xb - Xw, Xw - Xr] (eq. 35)
  const std::array<double, 5> x{m.vb, m.vw, m.fhyd, m.xb - m.xw, m.xw - m.xr};
  double ea = 0;
  for (int i = 0; i < 5; ++i) ea -= K_[i] * x[i];  // eq. 36: ea = -K x
  return {m.seq, m.t, std::clamp(ea, -limit_, limit_)};  // the D/A range
}

std::unique_ptr<ControlLaw> make_law(const std::string& name, const config::Params& params) {
  if (name == "pa")
    return std::make_unique<PoleAssignmentLaw>(design_for_law(params).K, params.servovalve.voltage_limit);
  if (name == "passive") return std::make_unique<PassiveLaw>();
  throw std::invalid_argument(fmt::format("make_law: unknown controller \"{}\" (expected pa or passive)", name));
}

}  // namespace qcar::controller
