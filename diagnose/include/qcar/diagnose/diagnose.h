#pragma once
// qcar diagnose: what the simulation gets wrong, its cause, the extended
// model and the gain (issue 5).
//
// 1. The baseline model is re-simulated from the measured inputs (open
//    loop, replay.h) and compared on every measured channel: residual RMS
//    against the channel's noise floor (stats.h), Ljung-Box whiteness,
//    residual/input cross-correlation, and where the residual concentrates
//    (time windows; operating regions: body-velocity reversals, large
//    suspension travel, compression strokes, tyre unloading, spool and
//    actuator-velocity reversals).
// 2. The record is split: the first `train_fraction` is the training
//    segment, the rest the held-out segment no fit ever sees. Each
//    candidate of the catalogue (catalogue.h) is fitted on the training
//    segment (fit.h) and judged on the held-out one by the drop of the
//    noise-normalised residual sum of squares S = sum_c sum_i (r_ci/sigma_c)^2:
//      LR = S_before - S_after, significant when LR > chi2_{1-alpha}(k)
//      (k fitted parameters) and the drop is at least min_gain of S_before;
//    ranked by held-out gain (1 - sqrt(S_after/S_before)), with BIC on the
//    training segment (S_train + k ln n) reported beside it.
//    Residuals are prewhitened by a noise model of each channel (white or
//    coloured sensor noise plus the road sensor's noise passed on), and a
//    candidate's gain counts only beyond what the same change gains on a
//    record the model explains by construction with such noise.
// 3. Forward selection: the best significant effect is added, every other
//    effect is refitted jointly with it, and the next is added only while
//    significant against the model so far; a look-alike may take a
//    cause's place; backward elimination drops what the final model does
//    not need.
// 4. Verdict: nothing_missing (no significant effect and the baseline
//    residual at the floor and white), explained (effects found and the
//    extended model's residual at its floor and white), unexplained
//    (otherwise: what remains is reported).
// The steps are callable one by one (pipeline.h); docs/diagnose.md.

#include <functional>
#include <optional>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "qcar/config/params.h"
#include "qcar/diagnose/catalogue.h"
#include "qcar/diagnose/fit.h"
#include "qcar/diagnose/replay.h"
#include "qcar/diagnose/stats.h"
#include "qcar/plant/rig.h"
#include "qcar/recorder/measured_csv.h"

namespace qcar::diagnose {

/// Bad input for a diagnosis (wrong mode, too short): the CLI maps it to exit 2.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class Verdict { Explained, NothingMissing, Unexplained };
std::string to_string(Verdict v);

struct Options {
  double train_fraction = 0.65;
  double alpha = 1e-3;        ///< significance level of the LR test
  double min_gain = 0.02;     ///< least relative drop of the held-out S to count
  int max_effects = 3;
  /// Effects refitted jointly in each later round: those that helped alone
  /// first, then the others.
  int round2_candidates = 16;
  /// "At the noise floor": held-out RMS <= floor_ratio x noise floor on every channel.
  double floor_ratio = 1.25;
  /// "White": structured fraction (mean autocorrelation over the lags) <= this.
  /// Together with floor_ratio this bounds the correlated power left to
  /// about 0.7 noise variances; sensor quantisation while the body is stuck
  /// and input noise passed on by the model are correlated too.
  double max_structured = 0.45;
  int lags = 20;              ///< Ljung-Box lags
  /// Estimate each sensor's noise colour (white + AR); false: white noise
  /// at the difference estimate, as before coloured noise was modelled.
  bool noise_colour = true;
  int test_lags = 25;         ///< lags of the two residual tests (autocorrelation, input cross-correlation)
  FitOptions fit;
  /// Restrict the catalogue (empty = every applicable candidate).
  std::vector<std::string> only;
  /// Progress lines (stderr in the CLI); may be empty.
  std::function<void(const std::string&)> progress;
};

struct ChannelSummary {
  Channel channel = Channel::Xb;
  double noise_floor = 0;
  double rms_heldout = 0;
  double rms_train = 0;
  double ratio = 0;  ///< rms_heldout / noise_floor
  WhitenessTest whiteness;   ///< on the held-out residual
  CrossCorrelation input_xcorr;  ///< largest of `independence` at lags >= 0
  /// The residual tests (stats.h) on the prewhitened held-out residual:
  /// its autocorrelation, and its cross-correlation with each input's
  /// increments (xr; ua in active mode), with 99 % bands.
  ResidualTest autocorrelation;
  std::vector<ResidualTest> independence;
  std::vector<double> window_ratio;  ///< RMS / floor in 10 equal time windows of the record
};

struct NamedValue {
  std::string name, unit;
  double value = 0, baseline = 0;
  /// Standard error of the fitted value (FitResult::std_errors); infinite
  /// when these data do not determine it.
  double std_error = std::numeric_limits<double>::infinity();
  bool plausible = true;  ///< inside the catalogue's physically plausible range (ParamSpec)
  /// The data determine the value: its standard error is at most half of it.
  bool identified() const { return std_error <= 0.5 * std::abs(value); }
};

struct CandidateReport {
  std::string name, description;
  int round = 1;
  std::vector<NamedValue> params;
  double train_cost = 0, heldout_cost = 0, heldout_cost_before = 0;
  double gain_pct = 0;   ///< 100 (1 - sqrt(S_after / S_before)), held-out, all channels
  double lr = 0, critical = 0, p_value = 1;
  /// What the same fitted change gains, on the held-out cost, on a record
  /// the model so far explains by construction with noise like the data's
  /// (errors in the inputs: a parameter that damps the model's response to
  /// the road sensor's noise lowers every residual). It is taken off `lr`.
  double noise_gain = 0;
  double bic = 0, delta_bic = 0;
  int dof = 1;
  bool significant = false;
  std::vector<double> rms_before, rms_after;  ///< per channel, held-out
  std::string evidence;
  std::string failure;  ///< why it could not be fitted or judged (empty when it was)
  /// Why a fit that lowers the held-out cost is still not a finding: a value
  /// outside its plausible range, or every value indistinguishable from the
  /// baseline's (empty when neither).
  std::string rejected;
  long simulations = 0;
  int iterations = 0;
  double seconds = 0;
  std::vector<double> z;  ///< fitted scaled variables
  std::vector<double> std_errors;  ///< of every value of the fitted extension (FitResult)
};

/// The noise model of one channel (or of the road sensor, `input`).
struct NoiseReport {
  std::string channel;
  SensorNoise sensor;      ///< the sensor's own noise (white + AR(1))
  double passed_on = 0;    ///< standard deviation of the road sensor's noise passed on by the model
  double floor = 0;        ///< sqrt(sensor^2 + passed_on^2)
  int ar_order = 0;        ///< order of the prewhitening AR model
};

struct Segment {
  std::size_t train_rows = 0, heldout_begin = 0, rows = 0;
  double train_end_s = 0, heldout_begin_s = 0, heldout_end_s = 0;
};

struct Result {
  Verdict verdict = Verdict::Unexplained;
  /// The data carry no measurement noise (every channel's noise estimate is
  /// below 10 x the integrator's rtol of its signal RMS): the floor is the
  /// numerical precision of the re-simulation (issue 16, item 3).
  bool noise_free = false;
  /// Causes forward selection chose that backward elimination removed
  /// because they were no longer significant in the final joint model.
  std::vector<std::string> eliminated;
  /// A cause whose look-alike (the voltage dead zone and the overlapped
  /// spool) fitted the held-out data alone as well, within the noise's
  /// variability (chi2 at the significance level, 1 dof): the data do not
  /// tell them apart, and it is said so.
  std::vector<std::string> ties;
  std::string summary;
  std::string remaining;  ///< what the extended model still misses (unexplained)
  plant::Mode mode = plant::Mode::Passive;
  std::string input;
  std::vector<Channel> channels;
  std::vector<ChannelSummary> baseline, extended;
  /// The noise model: the road sensor's first (when estimated), then one per channel.
  std::vector<NoiseReport> noise;
  std::vector<Concentration> regions;  ///< of the baseline residual, whole record
  std::vector<CandidateReport> candidates;  ///< round 1, best first
  std::vector<CandidateReport> causes;      ///< selected, in order
  std::vector<std::string> extended_effects;
  config::Params baseline_params, extended_params;
  Segment segment;
  double baseline_heldout_cost = 0, extended_heldout_cost = 0;
  // For the report.
  std::vector<double> t;
  std::vector<std::vector<double>> measured;  ///< per channel
  Trace baseline_trace, extended_trace;
  double seconds = 0;
  long simulations = 0;
};

/// Mode of a diagnosis: `requested` if given (checked against the file's
/// metadata and columns), else the file's `mode:`, else InputError.
plant::Mode resolve_mode(const recorder::MeasuredData& m, const std::optional<std::string>& requested);

/// The whole diagnosis. Throws InputError for data it cannot diagnose.
Result run_diagnosis(const recorder::MeasuredData& measured, plant::Mode mode, const config::Params& baseline,
                     const Options& opt = {});

}  // namespace qcar::diagnose
