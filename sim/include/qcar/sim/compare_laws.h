#pragma once
// `qcar compare-laws`: the same road, several laws, in-process (each run is
// run_closed_loop, the very run a lockstep DDS run equals bit for bit), and
// the figures side by side (docs/laws.md):
//   body acceleration  RMS, and ISO 2631-1 Wk-weighted RMS a_w, crest factor, VDV
//   suspension travel  Xw - Xb: max |.|, RMS
//   tyre load          dynamic tyre force kt (Xr - Xw): max |.|, RMS, RMS / static load (Mb + Mw) g
//   command            max |ua|, non-finite answers refused (plugins)
#include <string>
#include <vector>

#include "qcar/config/params.h"
#include "qcar/plant/rig.h"
#include "qcar/road/road.h"

namespace qcar::sim {

struct LawFigures {
  std::string spec;  ///< as asked ("NAME" or "NAME@CONFIG")
  std::string name;  ///< the law's own name
  double ab_rms = 0;
  bool wk = false;   ///< Wk applies (sample rate >= 400 Hz)
  double aw_rms = 0, aw_crest = 0, vdv = 0;
  double susp_max = 0, susp_rms = 0;
  double tyre_load_max = 0, tyre_load_rms = 0, tyre_load_ratio = 0;
  double ua_max = 0;
  std::size_t samples = 0;
};

struct CompareSpec {
  config::Params params;
  plant::Mode mode = plant::Mode::Active;
  road::RoadSpec road;
  double duration = 0;  ///< <= 0: the road's own
  std::vector<std::string> laws;
};

std::vector<LawFigures> compare_laws(const CompareSpec& spec);

}  // namespace qcar::sim
