#pragma once
// The HTML report of a diagnosis: one self-contained page (no external
// file, script or font), plots drawn as inline SVG by qcar::report:
// measured vs baseline vs extended time histories, the residuals, the
// residual against the variable that explains it (for body friction the
// fitted friction force against body velocity: the hysteresis of the
// paper's Fig. 2), and the ranking table.

#include <string>

#include "qcar/diagnose/diagnose.h"

namespace qcar::diagnose {

/// The page.
std::string render_report(const Result& r);

}  // namespace qcar::diagnose
