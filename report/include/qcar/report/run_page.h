#pragma once
// The page of one run of the real loop (`qcar run --out DIR` writes it as
// DIR/report.html; `qcar record report FILE.mcap` draws it from a
// recording): time histories, which controller drove each period (fallback
// periods shaded, swaps and kills marked), the command round trip over time
// and its histogram, deadline misses. The caller fills RunData from its
// source (signals.csv + the plant's timing CSV, or an MCAP file); this file
// only draws.
//
// Figure ids (the tests look them up): run-controller, run-ab, run-x,
// run-susp, run-ua, run-fhyd (when there is a force), run-roundtrip,
// run-roundtrip-hist. Spans data-span="fallback"; markers
// data-marker="swap" (the controller column changes to another live
// controller), "fallback" (to 0), "kill" / "stop" (the scenario's).

#include <string>
#include <utility>
#include <vector>

namespace qcar::report {

struct RunData {
  std::string title;                                        ///< page title
  std::string source;                                       ///< where the data came from (shown)
  std::vector<std::pair<std::string, std::string>> facts;  ///< scenario, timing, counters
  double rate = 0;                                          ///< control rate [Hz]
  std::vector<double> t;                                    ///< t_k [s]
  struct Signal {
    std::string name, unit;
    std::vector<double> v;  ///< one per period (empty: not available)
  };
  Signal xr{"xr road", "m", {}}, xb{"xb body", "m", {}}, xw{"xw wheel", "m", {}};
  Signal ab{"ab body acceleration", "m/s^2", {}}, ua{"ua servovalve command", "V", {}};
  Signal fhyd{"Fhyd hydraulic force", "N", {}};
  std::vector<double> controller;  ///< id of the controller whose command drove period k (0 = fallback)
  std::vector<double> fallback;    ///< 1 = the plant's fallback (ua = 0) in period k
  std::vector<double> on_time;     ///< 1 = command k arrived within its deadline (optional)
  std::vector<double> round_trip_ms;  ///< measurement k out -> command k in [ms] per period (NaN: none)
  std::string round_trip_how;         ///< how the round trip was measured (caption)
  struct Event {
    double t;            ///< [s] run time (the t axis)
    std::string kind;    ///< "kill" | "stop" | "start"
    std::string label;
  };
  std::vector<Event> events;
  std::vector<std::string> notes;  ///< shown under the facts (e.g. how events map to t)
};

/// The page (throws std::invalid_argument when t is empty or a column's
/// length differs from t's).
std::string render_run_page(const RunData& run);

}  // namespace qcar::report
