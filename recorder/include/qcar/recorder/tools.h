#pragma once
// What `qcar record info|cat|export|recover` do, as functions writing to a
// stream (the CLI in cli.h wires them to options). Every failure throws
// std::runtime_error (mcap::McapError, cdr::CdrError, FormatError) with a
// message naming the file; nothing partial is written.

#include <cstdint>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "qcar/recorder/measured_csv.h"

namespace qcar::recorder {

/// Summary of a recording: status (complete/truncated), topics, types,
/// counts, rates, QoS metadata, time span, metadata records (e.g. losses).
void record_info(const std::string& path, std::ostream& out, bool json = false);

/// One JSON object per message (topic, sequence, log/publish time and the
/// fields decoded from the file's own omgidl schema; hex if undecodable).
void record_cat(const std::string& path, std::ostream& out, const std::vector<std::string>& topics = {},
                std::optional<std::uint64_t> limit = {});

struct ExportOptions {
  std::string topic;                  ///< source topic; default: the Measurement (else PlantState) channel
  std::optional<std::uint64_t> rig;   ///< which rig key, if several were recorded
  std::string ua_from = "auto";       ///< auto | state | command | none
};

/// Builds the measured-data table of a recording (validated as the reader
/// would: >= 100 rows, uniform step, ...). Notes (e.g. truncation) go to `log`.
MeasuredData export_measured(const std::string& path, const ExportOptions& options, std::ostream& log);

/// export_measured + write_measured_csv(out_csv) (atomic).
void record_export(const std::string& path, const std::string& out_csv, const ExportOptions& options,
                   std::ostream& log);

/// Rewrites a truncated (or complete) recording with indexes, summary and
/// footer; `out` empty = in place (atomically).
void record_recover(const std::string& path, const std::string& out, std::ostream& log);

}  // namespace qcar::recorder
