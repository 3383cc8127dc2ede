#pragma once
// Driving the model from a measured file's inputs (open loop).
//
// xr (and in active mode ua) of the file drive the rig; between samples they
// are interpolated by cubic Hermite with centred-difference slopes (C1,
// convention 8) or, for ua with input_hold = zoh, held. The rig starts at rest
// at the first sample. The result has the file's time grid and the
// measured-data columns the model produces (xr, xb, xw, ua, fhyd, p1, p2, ab, xs).

#include <string>

#include "qcar/config/params.h"
#include "qcar/plant/rig.h"
#include "qcar/recorder/measured_csv.h"

namespace qcar::sim {

/// Throws recorder::FormatError if the file lacks what `mode` needs.
recorder::MeasuredData simulate_inputs(const config::Params& params, plant::Mode mode,
                                       const recorder::MeasuredData& measured);

}  // namespace qcar::sim
