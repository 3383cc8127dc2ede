// DIR/report.html of `qcar run --out DIR` (see run_report.h).
#include "qcar/app/run_report.h"

#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>

#include "qcar/recorder/measured_csv.h"
#include "qcar/report/run_page.h"
#include "qcar/app/commands.h"

namespace qcar::app {

namespace {

struct TimingRow {
  std::int64_t meas_tx = 0, cmd_rx = 0;
};

/// The plant's timing CSV: k,road_tx,road_rx,meas_tx,meas_rx,cmd_tx,cmd_rx (ns, CLOCK_REALTIME).
std::vector<TimingRow> read_timing(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error(fmt::format("run report: cannot read the plant's timing file {}", path));
  std::string line;
  std::getline(f, line);
  if (line != "k,road_tx,road_rx,meas_tx,meas_rx,cmd_tx,cmd_rx")
    throw std::runtime_error(fmt::format("run report: {}:1: unexpected header '{}'", path, line));
  std::vector<TimingRow> rows;
  for (std::size_t n = 2; std::getline(f, line); ++n) {
    std::int64_t v[7];
    std::istringstream in(line);
    char comma = 0;
    for (int i = 0; i < 7; ++i) {
      if (!(in >> v[i]) || (i < 6 && !(in >> comma && comma == ',')))
        throw std::runtime_error(fmt::format("run report: {}:{}: not 7 integers: '{}'", path, n, line));
    }
    if (v[0] != static_cast<std::int64_t>(rows.size()))
      throw std::runtime_error(fmt::format("run report: {}:{}: period {} where {} was expected", path, n, v[0], rows.size()));
    rows.push_back({v[3], v[6]});
  }
  return rows;
}

}  // namespace

std::vector<std::string> plant_timing_args(const std::string& path) { return {"--timing-csv", path}; }

void write_run_report(const RunReportInput& in, const std::string& out_html) {
  const auto d = recorder::read_measured_csv(in.signals_csv);
  report::RunData r;
  r.title = in.title;
  r.source = fmt::format("{} (the plant's signals) and {} (its per-period timestamps)", in.signals_csv, in.timing_csv);
  r.facts = in.facts;
  r.rate = in.rate;
  r.t = d.col("t");
  const auto opt = [&](const char* c) { return d.has(c) ? d.col(c) : std::vector<double>{}; };
  r.xr.v = opt("xr");
  r.xb.v = opt("xb");
  r.xw.v = opt("xw");
  r.ab.v = opt("ab");
  r.ua.v = opt("ua");
  r.fhyd.v = opt("fhyd");
  r.controller = opt("controller");
  r.fallback = opt("fallback");
  r.on_time = opt("on_time");
  const std::size_t n = r.t.size();

  std::vector<TimingRow> tm;
  if (!in.timing_csv.empty()) tm = read_timing(in.timing_csv);
  if (!tm.empty()) {
    r.round_trip_ms.assign(n, NAN);
    for (std::size_t k = 0; k < n && k < tm.size(); ++k)
      if (tm[k].meas_tx > 0 && tm[k].cmd_rx > 0) r.round_trip_ms[k] = 1e-6 * static_cast<double>(tm[k].cmd_rx - tm[k].meas_tx);
    r.round_trip_how =
        "Round trip of period k: the plant received command k - the plant wrote measurement k, both on the plant's "
        "CLOCK_REALTIME (qcar-plant's per-period timing file); a period without command k has none.";
  } else {
    r.round_trip_how = "the plant wrote no timing file";
  }
  // Wall clock -> run time: the first period whose measurement went out at or
  // after the event (the timing file's meas_tx); without it, t = wall time.
  for (const auto& e : in.events) {
    const auto ns = in.start_realtime_ns + static_cast<std::int64_t>(e.wall_s * 1e9);
    double t = e.wall_s;
    std::string how = "wall time";
    if (!tm.empty()) {
      std::size_t k = 0;
      while (k < tm.size() && k < n && (tm[k].meas_tx == 0 || tm[k].meas_tx < ns)) ++k;
      if (k >= std::min(tm.size(), n)) {
        r.notes.push_back(fmt::format("{} at {:.2f} s wall time came after the plant's last period: not marked.", e.label,
                                      e.wall_s));
        continue;
      }
      t = r.t[k];
      how = fmt::format("period {}", k);
    }
    r.events.push_back({t, e.kind, fmt::format("{} at {:.2f} s wall ({})", e.label, e.wall_s, how)});
  }
  if (!in.events.empty())
    r.notes.push_back("The scenario's kills, stops and starts happen on the wall clock of `qcar run`; each is marked at "
                      "the first period whose measurement the plant wrote at or after it (its timing file). In lockstep "
                      "the run is not paced, so run time and wall time differ.");
  write_file_atomic(out_html, report::render_run_page(r));
}

}  // namespace qcar::app

namespace qcar::app {

std::vector<std::pair<std::string, std::string>> run_report_facts(const nlohmann::json& j) {
  std::vector<std::pair<std::string, std::string>> f;
  const auto str = [](const nlohmann::json& v) {
    return v.is_string() ? v.get<std::string>() : v.is_number_float() ? fmt::format("{:.6g}", v.get<double>()) : v.dump();
  };
  if (j.contains("scenario"))
    for (const auto& [k, v] : j["scenario"].items()) f.push_back({"scenario." + k, str(v)});
  if (j.contains("plant"))
    for (const auto& [k, v] : j["plant"].items()) f.push_back({"plant." + k, str(v)});
  if (j.contains("response"))
    for (const auto& [k, v] : j["response"].items())
      if (v.is_number()) f.push_back({"response." + k, fmt::format("{:.5g}", v.get<double>())});
  if (j.contains("wall_time_s")) f.push_back({"wall_time_s", fmt::format("{:.3f}", j["wall_time_s"].get<double>())});
  if (j.contains("recording")) f.push_back({"recording.file", str(j["recording"]["file"])});
  return f;
}

void add_run_report_events(RunReportInput& in, const std::string& role, double start, double kill, double stop) {
  if (start > 0) in.events.push_back({start, "start", fmt::format("{} started", role)});
  if (kill >= 0) in.events.push_back({kill, "kill", fmt::format("{} SIGKILL", role)});
  if (stop >= 0) in.events.push_back({stop, "stop", fmt::format("{} SIGTERM", role)});
}

}  // namespace qcar::app
