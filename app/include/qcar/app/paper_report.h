#pragma once
// `qcar paper --report paper.html`: everything `qcar paper` prints (its
// text and its tables) and the paper's figures drawn from qcar's own
// simulations, each captioned with the paper figure it stands for, the
// parameter set and settings, and the paper's printed numbers where it gives
// any (drawn as dashed reference lines). Figure ids (the tests look them up):
//   fig-friction-velocity, fig-friction-time          Fig. 2 (and Figs. 3-4)
//   fig-step-road, fig-step-ab, fig-step-xb, fig-step-vb, fig-step-susp,
//   fig-step-tyre, fig-step-ua, fig-step-fhyd          Figs. 10-17, Tables III-IV
//   fig-iso-psd                                        eq. 2, classes A-E
//   fig-iso-time, fig-iso-speed-ab, fig-iso-speed-susp Fig. 18, section 9
//   fig-transmissibility                               Table IV, section 8

#include <string>

#include <nlohmann/json.hpp>

#include "qcar/config/params.h"
#include "qcar/sim/paper.h"

namespace qcar::app {

/// The page; `report` is reproduce_paper(table, options)'s result.
std::string render_paper_report(const nlohmann::json& report, const config::Params& table, const sim::PaperOptions& options);

/// One-sided Welch PSD (Hann window, 50 % overlap) of x sampled at fs [Hz]:
/// (f [Hz], S [unit^2/Hz]) for f in (0, fs/2]. Throws std::invalid_argument
/// when x is shorter than one segment.
std::pair<std::vector<double>, std::vector<double>> welch_psd(const std::vector<double>& x, double fs,
                                                              std::size_t segment);

}  // namespace qcar::app

namespace qcar::app {
/// Why an HTML page cannot be written to `path` (its directory is missing or
/// not writable), or "" when it can: checked before any simulation runs.
std::string check_report_path(const std::string& path);
}  // namespace qcar::app
