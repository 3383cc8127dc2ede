// Open-loop re-simulation from a measured file's inputs (convention 8).
#include "qcar/sim/open_loop.h"

#include <fmt/format.h>

#include "qcar/plant/input.h"

namespace qcar::sim {

recorder::MeasuredData simulate_inputs(const config::Params& params, plant::Mode mode,
                                       const recorder::MeasuredData& in) {
  const bool active = mode == plant::Mode::Active;
  const auto& t = in.col("t");
  const auto& xr = in.col("xr");
  if (active && !in.has("ua"))
    throw recorder::FormatError(fmt::format("{}: mode active needs a 'ua' column", in.origin));
  const std::vector<double> zeros(t.size(), 0.0);
  const auto& ua = active ? in.col("ua") : zeros;
  // xr's slope: the file's vr column when it has one (an export of a
  // recording: the road's own Xr'), else centred differences.
  const auto dxr = in.has("vr") ? in.col("vr") : plant::centred_slopes(t, xr);
  const bool hold_ua = in.input_hold == recorder::InputHold::Zoh;
  const auto dua = hold_ua ? zeros : plant::centred_slopes(t, ua);

  plant::Rig rig(params, mode);
  rig.reset(t[0], xr[0]);

  recorder::MeasuredData out;
  out.metadata["format"] = "qcar-measured/1";
  out.metadata["mode"] = plant::to_string(mode);
  out.metadata["sample_rate_hz"] = fmt::format("{:.10g}", 1.0 / in.step());
  out.metadata["source"] = fmt::format("qcar simulate --inputs {}", in.origin);
  out.metadata["input_hold"] = hold_ua ? "zoh" : "smooth";
  out.mode = plant::to_string(mode);
  out.input_hold = in.input_hold;
  out.origin = in.origin;
  out.columns = {"t", "xr", "xb", "xw", "ab"};
  if (active) out.columns.insert(out.columns.end(), {"ua", "fhyd", "p1", "p2", "xs"});
  for (const auto& c : out.columns) out.data[c].reserve(t.size());

  auto record = [&](std::size_t i) {
    const plant::Sensors s = rig.sensors();
    out.data["t"].push_back(t[i]);
    out.data["xr"].push_back(s.xr);
    out.data["xb"].push_back(s.xb);
    out.data["xw"].push_back(s.xw);
    out.data["ab"].push_back(s.ab);
    if (active) {
      out.data["ua"].push_back(ua[i]);
      out.data["fhyd"].push_back(s.fhyd);
      out.data["p1"].push_back(s.p1);
      out.data["p2"].push_back(s.p2);
      out.data["xs"].push_back(s.xs);
    }
  };

  record(0);
  for (std::size_t i = 0; i + 1 < t.size(); ++i) {
    const plant::Hermite r{t[i], t[i + 1], xr[i], xr[i + 1], dxr[i], dxr[i + 1]};
    const plant::Hermite u = hold_ua ? plant::Hermite::hold(t[i], t[i + 1], ua[i])
                                     : plant::Hermite{t[i], t[i + 1], ua[i], ua[i + 1], dua[i], dua[i + 1]};
    rig.advance(r, u);
    record(i + 1);
  }
  return out;
}

}  // namespace qcar::sim
