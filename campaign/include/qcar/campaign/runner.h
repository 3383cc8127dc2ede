#pragma once
// Running campaign jobs and their result files (docs/campaign.md).
//
// simulate and compare-laws jobs run in the worker's own process through
// qcar::sim (compare_laws(): the figures of `qcar compare-laws --json`);
// run and diagnose jobs run `qcar run --json` / `qcar diagnose --json` as
// child processes. Each job's result is OUT/jobs/ID.json, written
// atomically (temporary + rename); a job with a result file is done.
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "qcar/campaign/campaign.h"

namespace qcar::campaign {

using ordered_json = nlohmann::ordered_json;

struct Outcome {
  bool ok = false;
  ordered_json figures = ordered_json::object();
  std::string error;    ///< why it failed (also appended to its log)
  int exit_status = 0;  ///< the command's exit status (1 for an in-process failure)
  std::string command;  ///< what ran
};

/// The executable running now (/proc/self/exe).
std::string self_executable();

/// Creates OUT/jobs, OUT/logs, OUT/params.
void make_folders(const Campaign& c);

/// Runs one job: writes its parameter file, runs it in-process or as a
/// child, appends what it says to its log. Never throws for the job's own
/// failure (the Outcome says).
Outcome execute_job(const Campaign& c, const Job& j, const std::string& qcar);

/// The result document of a job: id, status, factors, figures, provenance
/// (qcar version, commit, params hash, host, engine, wall time), attempts,
/// exit status, and for a failed job its log's last lines.
ordered_json result_json(const Campaign& c, const Job& j, const Outcome& o, double wall_s, int attempts,
                         const std::string& engine);

/// Writes the job's result atomically.
void write_result(const Campaign& c, const Job& j, const ordered_json& result);

/// The job's result if its file exists and parses (a torn or foreign file counts as none).
std::optional<ordered_json> read_result(const Campaign& c, const std::string& id);

/// The last `n` lines of a file ("" when missing).
std::vector<std::string> tail_lines(const std::string& path, std::size_t n);

/// Writes text to path atomically (temporary + rename); throws naming the path.
void write_atomic(const std::string& path, const std::string& text);

}  // namespace qcar::campaign
