#pragma once
// The HTML report of a diagnosis: one self-contained page (no external
// file, script or font), plots rendered by gnuplot to SVG and inlined:
// measured vs baseline vs extended time histories, the residuals, the
// residual against the variable that explains it (for body friction the
// fitted friction force against body velocity: the hysteresis of the
// paper's Fig. 2), and the ranking table.

#include <string>

#include "qcar/diagnose/diagnose.h"

namespace qcar::diagnose {

/// Runs `gnuplot` (must be on PATH; throws std::runtime_error naming it if
/// not) and returns the page.
std::string render_report(const Result& r);

/// gnuplot script -> SVG text (the script must not set the output).
std::string gnuplot_svg(const std::string& script, int width, int height);

}  // namespace qcar::diagnose
