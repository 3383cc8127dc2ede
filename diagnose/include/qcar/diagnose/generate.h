#pragma once
// Measured files with hidden effects, for the diagnosis' own tests and
// benchmark (and `qcar diagnose-generate`).
//
// The plant library (with whatever config::Effects and friction the `truth`
// parameter set switches on) is driven by a road of the road library (the
// paper's step input or an ISO 8608 road) and, on the active rig, by an open
// loop multisine valve voltage; its sensors are sampled, Gaussian noise is
// added and the result is quantised, per column. Fixed seeds: same spec,
// same file.

#include <cstdint>
#include <map>
#include <string>

#include "qcar/config/params.h"
#include "qcar/plant/rig.h"
#include "qcar/recorder/measured_csv.h"

namespace qcar::diagnose {

struct ColumnNoise {
  double sigma = 0;    ///< Gaussian noise standard deviation (column unit)
  double quantum = 0;  ///< quantisation step (0 = none)
};

struct GenerateSpec {
  plant::Mode mode = plant::Mode::Passive;
  config::Params truth;           ///< the plant that "measures" (effects on)
  std::string road = "step";      ///< road::RoadSpec text: step | iso:CLASS:KMH[:SEED]
  double duration = 10.0;         ///< [s]
  double rate = 1000.0;           ///< sample rate [Hz]
  std::uint64_t seed = 1;         ///< noise and multisine phases
  // Active rig: ua(t) = sum_k A sin(2 pi f_k t + phi_k), f_k log-spaced.
  double ua_rms = 0.3;            ///< [V]
  double ua_f_low = 0.5, ua_f_high = 15.0;  ///< [Hz]
  int ua_tones = 12;
  bool ua_zoh = false;            ///< ua held between samples (input_hold = zoh)
  std::map<std::string, ColumnNoise> noise;  ///< per column; default_noise() if empty
};

/// Typical transducer noise and resolution per column.
std::map<std::string, ColumnNoise> default_noise();

recorder::MeasuredData generate(const GenerateSpec& spec);

/// `truth` with one catalogue effect switched on at a clearly visible
/// magnitude, stated relative to the parameter set (scenarios of the
/// hidden-effect tests and the benchmark): e.g. body_friction with Fc =
/// 0.7 x the set's coulomb_force, Fs = 1.25 x its breakaway force; body_mass
/// x 1.2. `rate` [Hz] sets sensor_delay (5 samples), ua_rms the dead band.
/// Throws std::invalid_argument for an unknown name.
config::Params with_hidden_effect(config::Params truth, const std::string& effect, double rate, double ua_rms);

}  // namespace qcar::diagnose
