#pragma once
// The steps of export_measured (tools.h), in the order it runs them: load the
// recording, pick the source topic, decode its rows (one rig, one row per
// period), attach ua and vr, then build the table. Each throws
// std::runtime_error naming the file and topic.

#include <cstdint>
#include <map>
#include <optional>
#include <ostream>
#include <set>
#include <string>
#include <vector>

#include "qcar/recorder/mcap.h"
#include "qcar/recorder/measured_csv.h"
#include "qcar/recorder/tools.h"

namespace qcar::recorder::export_steps {

/// One decoded message: its numeric fields by name.
struct Row {
  std::map<std::string, double> v;
};

/// A recording read whole, and the look-ups every step shares.
struct Recording {
  std::string path;
  mcap::McapFile file;
  std::vector<std::string> names;  ///< "topic (Type)" of every channel, for the error messages

  /// The last component of the channel's schema name ("" without a schema).
  std::string type_of(const mcap::Channel& ch) const;
  /// The one channel of type `t`, nullptr when none; throws when two.
  const mcap::Channel* find_by_type(const std::string& t) const;
  /// Decodes every message of `ch` (throws when it cannot); the rig keys seen go to `rigs` when given.
  std::vector<Row> rows_of(const mcap::Channel& ch, std::set<std::uint64_t>* rigs = nullptr) const;
};

/// Reads `path` (a truncation is noted on `log`).
Recording load_recording(const std::string& path, std::ostream& log);

/// --topic, else the Measurement topic, else the PlantState topic.
const mcap::Channel& pick_source(const Recording& rec, const ExportOptions& o);

/// The source's rows: the chosen rig, one row per period, with t, xr, xb, xw.
struct SourceRows {
  std::vector<Row> rows;
  std::optional<double> rig;  ///< the rig kept; none = every row
  bool keeps(const Row& r) const;
};
SourceRows source_rows(const Recording& rec, const mcap::Channel& src, const ExportOptions& o, std::ostream& log);

/// The rows of `ch` of the kept rig by seq (the first of a seq).
std::map<double, Row> rows_by_seq(const Recording& rec, const mcap::Channel& ch, const SourceRows& s);

/// Sets ua on the rows as --ua-from says, leaving out (noted) the rows with
/// none; returns where ua came from, "" when the table gets no ua (passive).
std::string attach_ua(const Recording& rec, const mcap::Channel& src, const ExportOptions& o, SourceRows& s,
                      std::ostream& log);

/// Sets vr from the road topic when every row has one; returns whether it did.
bool attach_road_slope(const Recording& rec, SourceRows& s);

/// The table of the rows (sorted by t), with the run's provenance, validated
/// exactly as a reader will.
MeasuredData measured_table(const Recording& rec, const mcap::Channel& src, std::vector<Row> rows,
                            const std::string& ua_source, bool with_vr);

}  // namespace qcar::recorder::export_steps
