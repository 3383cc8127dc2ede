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

#include "qcar/report/page.h"
#include "qcar/report/plot.h"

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

/// The page's steps, in the order render_run_page runs them: check the
/// columns, find who drove each period, count the deadlines, then one
/// function per section of the page.
namespace run_page {

/// Throws std::invalid_argument for no periods or a column of another length.
void check(const RunData& r);
/// The control period [s]: 1 / rate, else the first step of t.
double period(const RunData& r);

/// Who drove: intervals of equal controller id; fallback = id 0 or the flag.
struct Drivers {
  struct Interval {
    double id;
    std::size_t k0, k1;  // first, last period
  };
  std::vector<double> ctl;          ///< per period: the driving controller id, 0 = fallback, NaN = unknown
  std::vector<Interval> intervals;  ///< none without a controller column
  std::vector<Span> spans;          ///< the fallback intervals
  std::vector<Marker> markers;      ///< swaps, fallbacks and takeovers, then the run's events
  /// Draws the spans and markers on `p`.
  void decorate(Plot& p) const;
};
Drivers who_drove(const RunData& r, double h);

/// Counters of the command stream.
struct Deadlines {
  std::size_t late = 0, fb = 0, over = 0, have_rt = 0;
  double med = 0, p99 = 0, mx = 0;  ///< round trip quantiles [ms] (NaN without round trips)
};
Deadlines count_deadlines(const RunData& r, const Drivers& d, double h);

void add_controllers_section(Page& page, const RunData& r, const Drivers& d, const Deadlines& c, double h);
void add_histories_section(Page& page, const RunData& r, const Drivers& d);
void add_round_trip_section(Page& page, const RunData& r, const Drivers& d, const Deadlines& c, double h);

}  // namespace run_page

}  // namespace qcar::report
