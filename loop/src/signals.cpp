// A closed-loop run's signals in the measured-data format (see signals.h).
#include "qcar/loop/signals.h"

#include <fmt/format.h>

namespace qcar::loop {

recorder::MeasuredData to_measured(const std::vector<LoopSample>& samples, plant::Mode mode, double control_rate,
                                   const std::string& controller, const std::string& source) {
  recorder::MeasuredData d;
  const bool active = mode == plant::Mode::Active;
  d.metadata["format"] = "qcar-measured/1";
  d.metadata["mode"] = plant::to_string(mode);
  d.metadata["sample_rate_hz"] = fmt::format("{:g}", control_rate);
  d.metadata["source"] = source;
  d.metadata["input_hold"] = active ? "zoh" : "smooth";
  d.metadata["controller"] = controller;
  d.mode = plant::to_string(mode);
  d.input_hold = active ? recorder::InputHold::Zoh : recorder::InputHold::Smooth;
  d.columns = {"t", "xr", "xb", "xw", "ab"};
  if (active) d.columns.insert(d.columns.end(), {"ua", "fhyd", "p1", "p2", "xs"});
  for (const auto& c : d.columns) d.data[c].reserve(samples.size());
  for (const auto& s : samples) {
    const auto& z = s.sensors;
    d.data["t"].push_back(z.t);
    d.data["xr"].push_back(z.xr);
    d.data["xb"].push_back(z.xb);
    d.data["xw"].push_back(z.xw);
    d.data["ab"].push_back(z.ab);
    if (active) {
      d.data["ua"].push_back(s.ua);
      d.data["fhyd"].push_back(z.fhyd);
      d.data["p1"].push_back(z.p1);
      d.data["p2"].push_back(z.p2);
      d.data["xs"].push_back(z.xs);
    }
  }
  return d;
}

}  // namespace qcar::loop
