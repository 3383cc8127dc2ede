#pragma once
// `qcar record report run.mcap [--out report.html]`: the page of a past run
// (report/run_page.h, as `qcar run --out DIR` draws it) from its recording:
// time histories and, per period, the controller and the command applied
// from qcar/state (controller, cmd_seq); round trips from the source
// timestamps: measurement k's (the plant wrote it) to the recorder's
// reception of command k (log time), with command k's rx_ns (the controller
// received measurement k) for the outward leg.

#include <ostream>
#include <string>

namespace qcar::recorder {

/// Writes the page atomically to `out_html` (default: FILE with .html for
/// .mcap); throws std::runtime_error naming the file when it has no
/// qcar/state topic, or one with several rigs and no `rig` given.
void record_report(const std::string& path, const std::string& out_html, std::ostream& log);

}  // namespace qcar::recorder
