#pragma once
// The steps of a diagnosis, each callable on its own (run_diagnosis runs
// them in this order):
//   plan_diagnosis  the split, the channels, the baseline re-simulation,
//                   the noise model per channel, the budgets, the catalogue;
//   fit_candidates  every candidate alone on the training segment, judged
//                   on the held-out one (round 1);
//   select_effects  forward selection, then backward elimination;
//   judge_result    the extended model, both residual tests and the verdict.
// A Plan holds what the steps share; it is neither copied nor moved (its
// FitData points into it).

#include <chrono>
#include <memory>
#include <vector>

#include "qcar/diagnose/diagnose.h"

namespace qcar::diagnose {

struct Plan {
  Plan() = default;
  Plan(const Plan&) = delete;
  Plan& operator=(const Plan&) = delete;

  const recorder::MeasuredData* m = nullptr;
  config::Params baseline;
  Options opt;
  ReplayInput input;
  FitData data;  ///< data.input == &input
  Segment seg;
  long sims = 0;
  long full_max_steps = 0;
  std::chrono::steady_clock::time_point t_start;
  Trace base_trace;
  std::vector<Candidate> catalogue;
  /// Noise-free data the baseline reproduces to numerical precision: nothing to fit.
  bool numerically_exact = false;
  /// Held-out cost, training cost (the BIC's start) and per-channel held-out RMS of the baseline.
  double S0 = 0, bic0 = 0;
  std::vector<double> rms0;
  /// A record the baseline explains by construction, with noise like the
  /// data's: the baseline's own output plus each sensor's noise sample, its
  /// road the measured one plus fresh road-sensor noise. What a candidate
  /// gains on it is gained from noise alone (noisy data only).
  ReplayInput noisy_input;
  std::vector<std::vector<double>> syn_measured;
  FitData syn_data;  ///< syn_data.input == &noisy_input, measured -> syn_measured
  double S_syn0 = 0;  ///< held-out cost of the baseline on that record
  /// Filled step by step.
  Result res;
  void progress(const std::string& line) const;
};

/// What forward selection and backward elimination chose.
struct Selection {
  Extension chosen;
  std::vector<double> z;
  double S = 0, bic = 0;
  std::vector<double> rms;
};

/// Throws InputError for data it cannot diagnose.
std::unique_ptr<Plan> plan_diagnosis(const recorder::MeasuredData& measured, plant::Mode mode,
                                     const config::Params& baseline, const Options& opt);
/// Round 1: every candidate alone, in catalogue order; also fills
/// plan.res.candidates, best first.
std::vector<CandidateReport> fit_candidates(Plan& plan);
/// Forward selection from the best significant candidate, then backward
/// elimination; fills plan.res.causes and plan.res.eliminated.
Selection select_effects(Plan& plan, const std::vector<CandidateReport>& round1);
/// The extended model, its residual tests and the verdict; the finished Result.
Result judge_result(Plan& plan, const Selection& sel);

}  // namespace qcar::diagnose
