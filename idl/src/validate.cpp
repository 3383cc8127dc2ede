// Checks of received samples: every value finite, time non-negative, the
// command within the D/A range.
#include "qcar/idl/validate.h"

#include <cmath>
#include <initializer_list>
#include <utility>

#include <fmt/format.h>

namespace qcar::idl {

namespace {
std::string first_non_finite(std::initializer_list<std::pair<const char*, double>> fields) {
  for (const auto& [name, v] : fields)
    if (!std::isfinite(v)) return fmt::format("{} = {} is not finite", name, v);
  return {};
}
}  // namespace

std::string invalid_reason(const msg::RoadSample& s) {
  auto r = first_non_finite({{"t", s.t()}, {"xr", s.xr()}, {"vr", s.vr()}});
  if (r.empty() && s.t() < 0) r = fmt::format("t = {} is negative", s.t());
  return r;
}

std::string invalid_reason(const msg::Measurement& m) {
  auto r = first_non_finite({{"t", m.t()}, {"xr", m.xr()}, {"xb", m.xb()}, {"xw", m.xw()}, {"vb", m.vb()},
                             {"vw", m.vw()}, {"fhyd", m.fhyd()}, {"p1", m.p1()}, {"p2", m.p2()}, {"ab", m.ab()},
                             {"xs", m.xs()}});
  if (r.empty() && m.t() < 0) r = fmt::format("t = {} is negative", m.t());
  return r;
}

std::string invalid_reason(const msg::ActuatorCommand& c, double ua_limit) {
  auto r = first_non_finite({{"t", c.t()}, {"ua", c.ua()}});
  if (r.empty() && std::abs(c.ua()) > ua_limit)
    r = fmt::format("ua = {} V is outside the D/A range +-{} V", c.ua(), ua_limit);
  return r;
}

}  // namespace qcar::idl
