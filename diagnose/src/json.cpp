// JSON contract of a diagnosis (see json.h).
#include "qcar/diagnose/json.h"

#include <cmath>

#include <nlohmann/json.hpp>

namespace qcar::diagnose {
namespace {

using nlohmann::json;

// Non-finite numbers are not JSON: write null.
json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json candidate_json(const CandidateReport& c, const std::vector<Channel>& ch) {
  json j;
  j["name"] = c.name;
  j["description"] = c.description;
  json params = json::object(), units = json::object(), baseline = json::object();
  json std_error = json::object(), identified = json::object(), plausible = json::object();
  for (const auto& p : c.params) {
    plausible[p.name] = p.plausible;
    params[p.name] = num(p.value);
    units[p.name] = p.unit;
    baseline[p.name] = num(p.baseline);
    std_error[p.name] = num(p.std_error);  // null: the data do not determine it
    identified[p.name] = p.identified();
  }
  j["params"] = params;
  j["param_units"] = units;
  j["param_baseline"] = baseline;
  j["param_std_error"] = std_error;
  j["param_identified"] = identified;
  j["param_plausible"] = plausible;
  if (!c.rejected.empty()) j["rejected"] = c.rejected;
  j["statistic"] = {{"name", "held-out likelihood ratio (SSR drop of the residual prewhitened by the noise model) and BIC"},
                    {"heldout_gain_pct", num(c.gain_pct)},
                    {"likelihood_ratio", num(c.lr)},
                    {"noise_gain", num(c.noise_gain)},
                    {"critical", num(c.critical)},
                    {"dof", c.dof},
                    {"p_value", num(c.p_value)},
                    {"bic", num(c.bic)},
                    {"delta_bic", num(c.delta_bic)},
                    {"heldout_ssr_before", num(c.heldout_cost_before)},
                    {"heldout_ssr_after", num(c.heldout_cost)},
                    {"significant", c.significant},
                    {"round", c.round}};
  j["gain_pct"] = num(c.gain_pct);
  json before = json::object(), after = json::object();
  for (std::size_t i = 0; i < ch.size() && i < c.rms_after.size(); ++i) {
    before[to_string(ch[i])] = num(c.rms_before[i]);
    after[to_string(ch[i])] = num(c.rms_after[i]);
  }
  j["rms_before"] = before;
  j["rms_after"] = after;
  j["evidence"] = c.evidence;
  j["fit"] = {{"simulations", c.simulations}, {"iterations", c.iterations}, {"seconds", num(c.seconds)}};
  return j;
}

json channel_map(const std::vector<ChannelSummary>& s, double ChannelSummary::*field) {
  json j = json::object();
  for (const auto& c : s) j[to_string(c.channel)] = num(c.*field);
  return j;
}

json residual_test_json(const ResidualTest& t) {
  json lags = json::array(), vals = json::array();
  for (std::size_t k = 0; k < t.values.size(); ++k) {
    lags.push_back(t.min_lag + static_cast<int>(k));
    vals.push_back(num(t.values[k]));
  }
  json j = {{"lags", lags}, {"values", vals}, {"bound99", num(t.bound99)}, {"peak", num(t.peak)},
            {"peak_lag", t.peak_lag}, {"outside_band", t.outside}};
  if (!t.input.empty()) j["input"] = t.input;
  return j;
}

// Both residual tests of every channel: the whiteness of the prewhitened
// residual and its independence of each input.
json residual_tests_json(const std::vector<ChannelSummary>& s) {
  json j = json::object();
  for (const auto& c : s) {
    json w = residual_test_json(c.autocorrelation);
    w["ljung_box_p"] = num(c.whiteness.p_value);
    w["structured_fraction"] = num(c.whiteness.structured_fraction);
    json ind = json::array();
    for (const auto& t : c.independence) ind.push_back(residual_test_json(t));
    j[to_string(c.channel)] = {{"whiteness", w}, {"independence", ind}};
  }
  return j;
}

json noise_json(const std::vector<NoiseReport>& noise) {
  json j = json::array();
  for (const auto& n : noise)
    j.push_back({{"channel", n.channel},
                 {"coloured", n.sensor.coloured},
                 {"white_std", num(n.sensor.white)},
                 {"ar_std", num(n.sensor.ar)},
                 {"ar_pole", num(n.sensor.rho)},
                 {"ar_poles", n.sensor.order},
                 {"evidence", num(n.sensor.evidence)},
                 {"band_lo_hz", num(n.sensor.band_lo_hz)},
                 {"passed_on_std", num(n.passed_on)},
                 {"floor", num(n.floor)},
                 {"prewhitening_order", n.ar_order}});
  return j;
}

}  // namespace

std::string to_json(const Result& r) {
  json j;
  j["verdict"] = to_string(r.verdict);
  j["summary"] = r.summary;
  j["noise_free"] = r.noise_free;
  j["eliminated"] = r.eliminated;
  j["ties"] = r.ties;
  j["input"] = r.input;
  j["mode"] = plant::to_string(r.mode);
  j["baseline_source"] = r.baseline_params.source;
  json b;
  b["rms"] = channel_map(r.baseline, &ChannelSummary::rms_heldout);
  b["noise_floor"] = channel_map(r.baseline, &ChannelSummary::noise_floor);
  b["rms_over_noise"] = channel_map(r.baseline, &ChannelSummary::ratio);
  json wp = json::object(), sf = json::object(), xc = json::object(), win = json::object();
  for (const auto& c : r.baseline) {
    wp[to_string(c.channel)] = num(c.whiteness.p_value);
    sf[to_string(c.channel)] = num(c.whiteness.structured_fraction);
    xc[to_string(c.channel)] = {{"max_abs", num(c.input_xcorr.max_abs)},
                                {"lag", c.input_xcorr.at_lag},
                                {"bound99", num(c.input_xcorr.bound99)}};
    json w = json::array();
    for (double v : c.window_ratio) w.push_back(num(v));
    win[to_string(c.channel)] = w;
  }
  b["whiteness_p"] = wp;
  b["whiteness_test"] = r.noise_free ? "none (noise-free data: numerical error is not white)"
                                 : "Ljung-Box on the held-out residual prewhitened by the noise model";
  b["structured_fraction"] = sf;
  b["input_cross_correlation"] = xc;
  b["time_windows_rms_over_noise"] = win;
  json regions = json::array();
  for (const auto& g : r.regions)
    regions.push_back({{"region", g.region},
                       {"fraction_of_samples", num(g.fraction_of_samples)},
                       {"power_ratio", num(g.power_ratio)},
                       {"share_of_excess", num(g.share_of_excess)}});
  b["regions"] = regions;
  b["residual_tests"] = residual_tests_json(r.baseline);
  j["baseline"] = b;
  json ex;
  ex["rms"] = channel_map(r.extended, &ChannelSummary::rms_heldout);
  ex["rms_over_noise"] = channel_map(r.extended, &ChannelSummary::ratio);
  json ewp = json::object(), esf = json::object();
  for (const auto& c : r.extended) {
    ewp[to_string(c.channel)] = num(c.whiteness.p_value);
    esf[to_string(c.channel)] = num(c.whiteness.structured_fraction);
  }
  ex["whiteness_p"] = ewp;
  ex["structured_fraction"] = esf;
  ex["residual_tests"] = residual_tests_json(r.extended);
  j["extended"] = ex;
  j["noise_model"] = noise_json(r.noise);

  json causes = json::array();
  for (const auto& c : r.causes) causes.push_back(candidate_json(c, r.channels));
  j["causes"] = causes;
  json cands = json::array();
  for (const auto& c : r.candidates) cands.push_back(candidate_json(c, r.channels));
  j["candidates"] = cands;

  json em;
  em["effects"] = r.extended_effects;
  json ep = json::object();
  for (const auto& c : r.causes)
    for (const auto& p : c.params) ep[p.name] = num(p.value);
  em["params"] = ep;
  j["extended_model"] = em;

  json g;
  json before = json::object(), after = json::object(), imp = json::object();
  for (std::size_t i = 0; i < r.baseline.size() && i < r.extended.size(); ++i) {
    const std::string k = to_string(r.baseline[i].channel);
    const double a = r.baseline[i].rms_heldout, e = r.extended[i].rms_heldout;
    before[k] = num(a);
    after[k] = num(e);
    imp[k] = num(a > 0 ? 100 * (a - e) / a : 0.0);
  }
  g["rms_before"] = before;
  g["rms_after"] = after;
  g["improvement_pct"] = imp;
  g["segment"] = {{"kind", "held-out"},
                  {"start_s", num(r.segment.heldout_begin_s)},
                  {"end_s", num(r.segment.heldout_end_s)},
                  {"start_row", r.segment.heldout_begin},
                  {"rows", r.segment.rows - r.segment.heldout_begin},
                  {"train_end_s", num(r.segment.train_end_s)},
                  {"train_rows", r.segment.train_rows}};
  j["gain"] = g;
  if (!r.remaining.empty()) j["remaining"] = r.remaining;
  j["timing"] = {{"seconds", num(r.seconds)}, {"simulations", r.simulations}};
  return j.dump(2) + "\n";
}

}  // namespace qcar::diagnose
