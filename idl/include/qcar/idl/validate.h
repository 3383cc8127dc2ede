#pragma once
// Checks of received samples. A process refuses a sample that fails them
// (message on stderr, counted in its Status) and keeps running.
#include <string>

#include "qcar.h"

namespace qcar::idl {

/// Empty when the sample is usable, else what is wrong with it (field and value).
std::string invalid_reason(const msg::RoadSample& s);
std::string invalid_reason(const msg::Measurement& m);
/// |ua| beyond `ua_limit` (the D/A range, servovalve.voltage_limit) is out of range.
std::string invalid_reason(const msg::ActuatorCommand& c, double ua_limit);

}  // namespace qcar::idl
