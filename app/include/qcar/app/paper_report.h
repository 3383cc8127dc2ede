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
#include "qcar/sim/closed_loop.h"
#include "qcar/sim/paper.h"

namespace qcar::report {
class Page;
}

namespace qcar::app {

/// The page; `report` is reproduce_paper(table, options)'s result.
std::string render_paper_report(const nlohmann::json& report, const config::Params& table, const sim::PaperOptions& options);

/// One-sided Welch PSD (Hann window, 50 % overlap) of x sampled at fs [Hz]:
/// (f [Hz], S [unit^2/Hz]) for f in (0, fs/2]. Throws std::invalid_argument
/// when x is shorter than one segment.
std::pair<std::vector<double>, std::vector<double>> welch_psd(const std::vector<double>& x, double fs,
                                                              std::size_t segment);

/// The page's steps, in the order render_paper_report runs them: settings and
/// the step-input runs first, then one function per section of the page, each
/// appending its heading, tables and figures to `page`.
namespace paper_page {

/// What every section reads besides the table: the parameter sets the
/// figures run on and the sentence every caption ends with.
struct Settings {
  config::Params general_friction;         ///< the table with general friction (eq. 9) on
  config::Params general_friction_design;  ///< the same on preset paper-design
  std::string set_text;                    ///< "Parameter set: ...; control rate ...; integrator ..."
};
Settings settings(const config::Params& table);

/// The step-input runs the friction and step sections both draw.
struct StepRuns {
  sim::ClosedLoopResult passive;         ///< general friction, passive rig
  sim::ClosedLoopResult active;          ///< general friction, PA active rig
  sim::ClosedLoopResult passive_simple;  ///< simple friction (eq. 10), passive rig
};
StepRuns run_step_input(const config::Params& table, const Settings& ctx);

void add_intro(report::Page& page, const Settings& ctx);
/// What `qcar paper` prints: its text, the appendix and Tables III, IV and section 9.
void add_text_and_tables(report::Page& page, const nlohmann::json& report);
/// Fig. 2 (and Figs. 3-4).
void add_friction_section(report::Page& page, const config::Params& table, const StepRuns& runs, const Settings& ctx);
/// Figs. 10-17, Tables III-IV.
void add_step_section(report::Page& page, const config::Params& table, const StepRuns& runs, const Settings& ctx);
/// Eq. 2, Fig. 18 and section 9: the three figures below under one heading.
void add_iso_section(report::Page& page, const nlohmann::json& report, const config::Params& table,
                     const sim::PaperOptions& opt, const Settings& ctx);
void add_iso_psd_figure(report::Page& page, const config::Params& table, const sim::PaperOptions& opt,
                        const Settings& ctx);
void add_iso_time_figure(report::Page& page, const config::Params& table, const sim::PaperOptions& opt,
                         const Settings& ctx);
void add_iso_speed_figures(report::Page& page, const nlohmann::json& report, const config::Params& table,
                           const sim::PaperOptions& opt, const Settings& ctx);
/// Table IV, section 8 (linear models).
void add_transmissibility_section(report::Page& page, const config::Params& table, const Settings& ctx);

}  // namespace paper_page

}  // namespace qcar::app

namespace qcar::app {
/// Why an HTML page cannot be written to `path` (its directory is missing or
/// not writable), or "" when it can: checked before any simulation runs.
std::string check_report_path(const std::string& path);
}  // namespace qcar::app
