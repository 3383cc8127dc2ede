#pragma once
// DIR/report.html of `qcar run --out DIR` (report/run_page.h draws it):
// read from the plant's signals.csv (its `controller`, `fallback`, `on_time`
// columns), the plant's per-period timing CSV (round trips: command k
// received - measurement k written, both on the plant's clock) and the
// scenario's kill/stop/start times, mapped from the run's wall clock to run
// time through the timing CSV's measurement timestamps.

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace qcar::app {

struct RunReportEvent {
  double wall_s = 0;   ///< seconds after the run's start (the scenario's kill/stop/start)
  std::string kind;    ///< "kill" | "stop" | "start"
  std::string label;
};

struct RunReportInput {
  std::string title;
  std::vector<std::pair<std::string, std::string>> facts;
  std::string signals_csv;        ///< the plant's --out
  std::string timing_csv;         ///< the plant's per-period timing (may be missing: no round trips)
  double rate = 0;                ///< control rate [Hz]
  std::int64_t start_realtime_ns = 0;  ///< CLOCK_REALTIME at the run's start
  std::vector<RunReportEvent> events;
};

/// The plant's option that writes the timing CSV to `path` (one place to
/// change when the plant's option is renamed).
std::vector<std::string> plant_timing_args(const std::string& path);

/// Builds the page and writes it atomically to `out_html`; throws
/// std::runtime_error naming the file on unreadable input.
void write_run_report(const RunReportInput& in, const std::string& out_html);

}  // namespace qcar::app

#include <nlohmann/json.hpp>

namespace qcar::app {

/// The facts table of the page from `qcar run`'s summary.json content.
std::vector<std::pair<std::string, std::string>> run_report_facts(const nlohmann::json& summary);

/// Adds a child's scenario start (> 0), kill and stop (>= 0) times as events.
void add_run_report_events(RunReportInput& in, const std::string& role, double start, double kill, double stop);

}  // namespace qcar::app
