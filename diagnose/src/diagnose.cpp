// The diagnosis pipeline (see diagnose.h).
#include "qcar/diagnose/diagnose.h"
#include "qcar/diagnose/pipeline.h"

#include "qcar/config/load.h"

#include "qcar/plant/rig_model.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <numeric>
#include <limits>
#include <random>

#include <fmt/format.h>

namespace qcar::diagnose {

std::string to_string(Verdict v) {
  switch (v) {
    case Verdict::Explained: return "explained";
    case Verdict::NothingMissing: return "nothing_missing";
    case Verdict::Unexplained: return "unexplained";
  }
  return "?";
}

plant::Mode resolve_mode(const recorder::MeasuredData& m, const std::optional<std::string>& requested) {
  std::optional<plant::Mode> file_mode;
  if (m.mode) {
    try {
      file_mode = plant::mode_from_string(*m.mode);
    } catch (const std::exception&) {
      throw InputError(fmt::format("{}: metadata 'mode: {}' is not passive or active", m.origin, *m.mode));
    }
  }
  plant::Mode mode;
  if (requested) {
    try {
      mode = plant::mode_from_string(*requested);
    } catch (const std::exception&) {
      throw InputError(fmt::format("--mode '{}' is not passive or active", *requested));
    }
    if (file_mode && *file_mode != mode)
      throw InputError(fmt::format("{}: --mode {} does not match the file's 'mode: {}'", m.origin, *requested,
                                   *m.mode));
  } else if (file_mode) {
    mode = *file_mode;
  } else {
    throw InputError(fmt::format("{}: the file has no 'mode:' metadata; give --mode passive|active", m.origin));
  }
  if (mode == plant::Mode::Active && !m.has("ua"))
    throw InputError(fmt::format("{}: mode active needs a 'ua' column (the servovalve command)", m.origin));
  return mode;
}

namespace {

using Clock = std::chrono::steady_clock;

/// Noise estimates below this fraction of the signal's RMS (or below
/// kNumericalFactor x the integrator's rtol of it) are numerical error.
constexpr double kNoiseFreeRelative = 1e-8;
/// The numerical floor of noise-free data: this many times the integrator's tolerance.
constexpr double kNumericalFactor = 10.0;
/// Largest order of the AR noise model.
constexpr int kNoiseArOrder = 40;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::vector<double> residual(const std::vector<double>& m, const std::vector<double>& s, std::size_t b,
                             std::size_t e) {
  std::vector<double> r(e - b);
  for (std::size_t i = b; i < e; ++i) r[i - b] = m[i] - s[i];
  return r;
}

std::vector<double> increments(const std::vector<double>& u, std::size_t b, std::size_t e) {
  std::vector<double> d(e - b, 0.0);
  for (std::size_t i = std::max<std::size_t>(b, 1); i < e; ++i) d[i - b] = u[i] - u[i - 1];
  return d;
}

// Slopes of y at the samples by the five-point stencil (centred where it
// fits, the three-point one near the ends): a second input reconstruction
// for the numerical floor of noise-free data.
std::vector<double> fourth_order_slopes(const std::vector<double>& t, const std::vector<double>& y) {
  std::vector<double> d = hermite_slopes(t, y);
  for (std::size_t i = 2; i + 2 < y.size(); ++i) {
    const double h = 0.25 * (t[i + 2] - t[i - 2]);
    d[i] = (-y[i + 2] + 8 * y[i + 1] - 8 * y[i - 1] + y[i - 2]) / (12 * h);
  }
  return d;
}

// One-sided (backward) difference slopes: a first-order reconstruction.
std::vector<double> backward_slopes(const std::vector<double>& t, const std::vector<double>& y) {
  std::vector<double> d = hermite_slopes(t, y);
  for (std::size_t i = 1; i < y.size(); ++i) d[i] = (y[i] - y[i - 1]) / (t[i] - t[i - 1]);
  return d;
}

using Context = Plan;

// `noise`: the noise model to judge by (the plan's when null).
std::vector<ChannelSummary> summarise(const Context& cx, const Trace& tr, const FitData* noise = nullptr) {
  const FitData& d = noise != nullptr ? *noise : cx.data;
  std::vector<ChannelSummary> out;
  const std::size_t n = cx.seg.rows, h0 = cx.seg.heldout_begin;
  for (std::size_t c = 0; c < d.channels.size(); ++c) {
    ChannelSummary s;
    s.channel = d.channels[c];
    s.noise_floor = d.sigma[c];
    const auto& m = *d.measured[c];
    const auto& sim = tr.at(s.channel);
    const auto r_all = residual(m, sim, 0, n);
    s.rms_train = rms(r_all, 0, cx.seg.train_rows);
    s.rms_heldout = rms(r_all, h0, n);
    s.ratio = s.rms_heldout / s.noise_floor;
    // Whiteness of the held-out residual prewhitened by the noise model: a
    // small p means "not the noise the data carry", not merely "coloured".
    const auto e_h = normalised_residual(tr, d, c, h0, n);
    s.whiteness = ljung_box(e_h, std::min<int>(cx.opt.lags, static_cast<int>(e_h.size()) / 4));
    const int tl = std::min<int>(cx.opt.test_lags, static_cast<int>(e_h.size()) / 4);
    s.autocorrelation = whiteness_test(e_h, tl);
    s.independence.push_back(independence_test(e_h, increments(cx.input.xr, h0, n), tl, "xr"));
    if (cx.input.mode == plant::Mode::Active)
      s.independence.push_back(independence_test(e_h, increments(cx.input.ua, h0, n), tl, "ua"));
    CrossCorrelation xc;
    xc.bound99 = s.autocorrelation.bound99;
    for (const auto& t : s.independence)
      for (std::size_t k = 0; k < t.values.size(); ++k) {
        const int lag = t.min_lag + static_cast<int>(k);
        if (lag >= 0 && std::abs(t.values[k]) > xc.max_abs) {
          xc.max_abs = std::abs(t.values[k]);
          xc.at_lag = lag;
        }
      }
    s.input_xcorr = xc;
    constexpr int kWindows = 10;
    for (int w = 0; w < kWindows; ++w) {
      const std::size_t b = n * static_cast<std::size_t>(w) / kWindows, e = n * static_cast<std::size_t>(w + 1) / kWindows;
      s.window_ratio.push_back(rms(r_all, b, e) / s.noise_floor);
    }
    out.push_back(std::move(s));
  }
  return out;
}

// At the floor on every channel (and white, unless the data are noise-free:
// numerical error is not white, and its size is all that can be judged).
bool at_floor(const std::vector<ChannelSummary>& s, const Options& o, bool noise_free = false) {
  for (const auto& c : s)
    if (c.ratio > o.floor_ratio || (!noise_free && c.whiteness.structured_fraction > o.max_structured)) return false;
  return true;
}

double total(const std::vector<double>& v) { return std::accumulate(v.begin(), v.end(), 0.0); }

// The operating regions of the baseline record.
std::vector<Concentration> regions(const Context& cx, const Trace& tr, const config::Params& p) {
  const std::size_t n = cx.seg.rows;
  std::vector<double> r2(n, 0.0);
  for (std::size_t c = 0; c < cx.data.channels.size(); ++c) {
    const auto& m = *cx.data.measured[c];
    const auto& s = tr.at(cx.data.channels[c]);
    for (std::size_t i = 0; i < n; ++i) {
      const double r = (m[i] - s[i]) / cx.data.sigma[c];
      r2[i] += r * r / static_cast<double>(cx.data.channels.size());
    }
  }
  std::vector<double> r(n);
  for (std::size_t i = 0; i < n; ++i) r[i] = std::sqrt(r2[i]);
  std::vector<Concentration> out;
  auto add = [&](const std::string& name, const std::vector<char>& mask) {
    const auto k = std::count(mask.begin(), mask.end(), 1);
    if (k == 0 || static_cast<std::size_t>(k) == n) return;
    out.push_back(concentration(name, r, mask, 1.0));
  };
  const auto& xb = cx.m->col("xb");
  const auto& xw = cx.m->col("xw");
  const double rms_vb = rms(tr.vb);
  std::vector<char> mask(n);
  for (std::size_t i = 0; i < n; ++i) mask[i] = std::abs(tr.vb[i]) < 0.2 * rms_vb;
  add("body-velocity reversals", mask);
  double max_travel = 0;
  for (std::size_t i = 0; i < n; ++i) max_travel = std::max(max_travel, std::abs(xw[i] - xb[i]));
  for (std::size_t i = 0; i < n; ++i) mask[i] = std::abs(xw[i] - xb[i]) > 0.5 * max_travel;
  add("large suspension travel", mask);
  for (std::size_t i = 0; i < n; ++i) mask[i] = tr.vw[i] - tr.vb[i] > 0;
  add("compression strokes", mask);
  const double static_load = (p.passive.body_mass + p.passive.wheel_mass) * p.model.gravity;
  const auto& xw_sim = tr.at(Channel::Xw);
  for (std::size_t i = 0; i < n; ++i)
    mask[i] = p.passive.tyre_stiffness * (cx.input.xr[i] - xw_sim[i]) < -0.5 * static_load;
  add("tyre unloading", mask);
  if (cx.input.mode == plant::Mode::Active) {
    const double rms_xs = rms(tr.xs);
    for (std::size_t i = 0; i < n; ++i) mask[i] = std::abs(tr.xs[i]) < 0.2 * rms_xs;
    add("spool reversals", mask);
    std::vector<double> dv(n);
    for (std::size_t i = 0; i < n; ++i) dv[i] = tr.vb[i] - tr.vw[i];
    const double rms_dv = rms(dv);
    for (std::size_t i = 0; i < n; ++i) mask[i] = std::abs(dv[i]) < 0.2 * rms_dv;
    add("actuator-velocity reversals", mask);
  }
  return out;
}

std::string fmt_value(double v, const std::string& unit) {
  if (unit == "m") {
    if (std::abs(v) < 1e-3) return fmt::format("{:.3g} um", v * 1e6);
    return fmt::format("{:.3g} mm", v * 1e3);
  }
  if (unit == "s") {
    if (std::abs(v) < 1) return fmt::format("{:.3g} ms", v * 1e3);
    return fmt::format("{:.3g} s", v);
  }
  if (unit == "m/s") return fmt::format("{:.3g} mm/s", v * 1e3);
  if (unit == "-") return fmt::format("{:.4g}", v);
  return fmt::format("{:.3g} {}", v, unit);
}

const Concentration* region(const std::vector<Concentration>& rs, const std::string& name) {
  for (const auto& r : rs)
    if (r.region == name) return &r;
  return nullptr;
}

std::string region_words(const std::vector<Concentration>& rs, const std::string& name) {
  const Concentration* r = region(rs, name);
  if (r == nullptr) return {};
  return fmt::format("{:.0f} % of the residual's excess power lies at {} ({:.0f} % of the samples, "
                     "power ratio {:.2g} inside/outside)",
                     100 * r->share_of_excess, name, 100 * r->fraction_of_samples, r->power_ratio);
}

// The independence test of the baseline residual, for effects that act
// through an input's history (a delay, a lag, a gain): each channel whose
// residual follows an input outside the 99 % band, and at which lag.
std::string xcorr_words(const std::string& name, const std::vector<ChannelSummary>& baseline) {
  static const std::vector<std::string> kThroughInputs = {"sensor_delay", "sensor_gain", "servovalve_lag",
                                                          "valve_deadband", "spool_overlap"};
  if (std::find(kThroughInputs.begin(), kThroughInputs.end(), name) == kThroughInputs.end()) return {};
  std::vector<std::string> parts;
  for (const auto& b : baseline)
    for (const auto& t : b.independence)
      if (t.outside > 0)
        parts.push_back(fmt::format("{} follows {} at lag {} (cross-correlation {:.2f}, band {:.2f})",
                                    to_string(b.channel), t.input, t.peak_lag, t.peak, t.bound99));
  if (parts.empty()) return {};
  return fmt::format("independence test of the baseline residual: {}", fmt::join(parts, "; "));
}

std::string evidence(const CandidateReport& c, const Result& res) {
  const auto& ch = res.channels;
  const auto& rs = res.regions;
  if (!c.failure.empty()) return c.failure;
  std::string where;
  if (c.name == "body_friction") where = region_words(rs, "body-velocity reversals");
  else if (c.name == "damper_asymmetry") where = region_words(rs, "compression strokes");
  else if (c.name == "spring_nonlinearity") where = region_words(rs, "large suspension travel");
  else if (c.name == "tyre_liftoff") where = region_words(rs, "tyre unloading");
  else if (c.name == "servovalve_lag" || c.name == "valve_deadband") where = region_words(rs, "spool reversals");
  else if (c.name == "actuator_friction") where = region_words(rs, "actuator-velocity reversals");
  std::string fitted;
  if (c.name == "body_friction" && c.params.size() == 4) {
    fitted = fmt::format("fitted Coulomb level {:.3g} N, breakaway {:.3g} N, Stribeck speed {}, viscous {:.3g} N s/m",
                         c.params[0].value, c.params[0].value + c.params[1].value,
                         fmt_value(c.params[2].value, "m/s"), c.params[3].value);
  } else if (c.params.empty()) {
    fitted = "switched on (no parameter)";
  } else {
    std::vector<std::string> parts;
    for (const auto& p : c.params)
      parts.push_back(fmt::format("{} {}{} (baseline {})", p.name, fmt_value(p.value, p.unit),
                                  std::isfinite(p.std_error) ? " +- " + fmt_value(p.std_error, p.unit) : "",
                                  fmt_value(p.baseline, p.unit)));
    fitted = "fitted " + fmt::format("{}", fmt::join(parts, ", "));
  }
  // A value the data leave open is reported as such, not as a finding.
  std::vector<std::string> open_values;
  for (const auto& p : c.params)
    if (!p.identified())
      open_values.push_back(std::isfinite(p.std_error)
                                ? fmt::format("{} (+- {:.0f} %)", p.name, 100 * p.std_error / std::abs(p.value))
                                : p.name);
  if (!open_values.empty())
    fitted += fmt::format("; not determined by these data: {}", fmt::join(open_values, ", "));
  std::vector<std::string> g;
  for (std::size_t i = 0; i < ch.size(); ++i) {
    const double b = c.rms_before[i], a = c.rms_after[i];
    g.push_back(fmt::format("{} {} -> {} ({:+.1f} %)", to_string(ch[i]), fmt_value(b, unit_of(ch[i])),
                            fmt_value(a, unit_of(ch[i])), b > 0 ? 100 * (a - b) / b : 0.0));
  }
  std::string s = fitted + "; held-out RMS " + fmt::format("{}", fmt::join(g, ", "));
  s += fmt::format("; likelihood ratio {:.4g} vs critical {:.3g} (chi2, {} dof){}, BIC change {:.4g}", c.lr, c.critical,
                   c.dof,
                   c.noise_gain > 0 ? fmt::format(" after {:.4g} that noise alone gains", c.noise_gain) : "",
                   c.delta_bic);
  if (!where.empty()) s = "baseline residual: " + where + "; " + s;
  const std::string follows = xcorr_words(c.name, res.baseline);
  if (!follows.empty()) s = follows + "; " + s;
  if (!c.rejected.empty()) s = c.rejected + "; " + s;
  return s;
}

// Why fitted values are not a finding (empty when they are): a value outside
// its plausible range or at a bound (class 6), or every value
// indistinguishable from the baseline's - within two standard errors, or
// within 1e-6 of it (noise-free data, issue 16 item 3).
std::string rejection(const Candidate& cand, std::vector<NamedValue>& params, const std::vector<double>& z,
                      bool switches_on) {
  std::vector<std::string> bad;
  for (std::size_t j = 0; j < params.size() && j < z.size(); ++j) {
    params[j].plausible = cand.params[j].plausible(z[j]);
    if (!params[j].plausible) {
      const auto& sp = cand.params[j];
      const double lo = std::max(sp.plausible_lo, sp.value(sp.z_lo)), hi = std::min(sp.plausible_hi, sp.value(sp.z_hi));
      bad.push_back(fmt::format("{} {} is outside its plausible range [{}, {}]", params[j].name,
                                fmt_value(params[j].value, params[j].unit), fmt_value(lo, params[j].unit),
                                fmt_value(hi, params[j].unit)));
    }
  }
  if (!bad.empty())
    return fmt::format("not a finding: {} (the form absorbs something else)", fmt::join(bad, "; "));
  // A candidate that switches a term on (friction model "none" -> "general",
  // say) is a finding even when its fitted values equal the parameter set's
  // inactive ones: the term itself is what the baseline lacks.
  if (params.empty() || switches_on) return {};
  for (const auto& p : params) {
    const double d = std::abs(p.value - p.baseline);
    const double tiny = 1e-6 * std::max(std::abs(p.baseline), std::abs(p.value));
    if (!(d <= tiny || (std::isfinite(p.std_error) && d <= 2 * p.std_error))) return {};
  }
  return "not a finding: every fitted value is indistinguishable from the baseline's (within two standard "
         "errors)";
}

// Fits `ext` (the last effect new) against the model so far and judges it.
CandidateReport judge(Context& cx, const config::Params& base, const Extension& ext,
                      const std::vector<std::vector<double>>& starts, double S_prev, double bic_prev,
                      const std::vector<double>& rms_prev, int round, const FitOptions* fit_opt = nullptr) {
  const auto t0 = Clock::now();
  const Candidate* last = ext.effects.back();
  CandidateReport r;
  r.name = last->name;
  r.description = last->description;
  r.round = round;
  r.dof = last->dof();
  const FitResult fr = fit_extension(base, ext, cx.data, starts, fit_opt ? *fit_opt : cx.opt.fit);
  r.simulations = fr.simulations;
  r.iterations = fr.iterations;
  r.z = fr.z;
  r.std_errors = fr.std_errors;
  r.heldout_cost_before = S_prev;
  r.rms_before = rms_prev;
  if (!fr.ok) {
    r.heldout_cost = S_prev;
    r.rms_after = rms_prev;
    r.failure = "not fitted: " + fr.message;
    r.evidence = r.failure;
    r.seconds = seconds_since(t0);
    return r;
  }
  // Parameters of the new effect (the last ones in z).
  const auto specs = ext.specs();
  const std::size_t off = specs.size() - last->params.size();
  for (std::size_t j = 0; j < last->params.size(); ++j)
    r.params.push_back({last->params[j].name, last->params[j].unit, fr.values[off + j], last->params[j].x0,
                        fr.std_errors[off + j]});
  r.train_cost = fr.train_cost;
  Trace tr;
  try {
    tr = replay(ext.apply(base, fr.z), cx.input, std::nullopt, false, cx.full_max_steps);
    ++r.simulations;
  } catch (const std::exception& e) {
    r.heldout_cost = S_prev;
    r.rms_after = rms_prev;
    r.failure = std::string("held-out simulation failed: ") + e.what();
    r.evidence = r.failure;
    r.seconds = seconds_since(t0);
    return r;
  }
  const auto ssr = weighted_ssr(tr, cx.data, cx.seg.heldout_begin, cx.seg.rows);
  r.heldout_cost = total(ssr);
  const double nh = static_cast<double>(cx.seg.rows - cx.seg.heldout_begin);
  for (std::size_t c = 0; c < ssr.size(); ++c) r.rms_after.push_back(std::sqrt(ssr[c] / nh) * cx.data.sigma[c]);
  r.gain_pct = 100 * (1 - std::sqrt(r.heldout_cost / S_prev));
  r.lr = S_prev - r.heldout_cost;
  if (ext.effects.size() > 1) {
    // A joint refit also refines the effects already chosen: credit the new
    // one only with what it adds to that refit. Its own share is the held-out
    // cost of the refitted model with the new effect switched off.
    Extension without = ext;
    without.effects.pop_back();
    const std::vector<double> z_without(fr.z.begin(), fr.z.begin() + static_cast<long>(off));
    double S_without = S_prev;
    try {
      const Trace tw = replay(without.apply(base, z_without), cx.input, std::nullopt, false, cx.full_max_steps);
      ++r.simulations;
      S_without = total(weighted_ssr(tw, cx.data, cx.seg.heldout_begin, cx.seg.rows));
    } catch (const std::exception&) {
    }
    r.lr = std::min(r.lr, S_without - r.heldout_cost);
  }
  r.critical = chi2_isf(cx.opt.alpha, r.dof);
  if (r.lr > r.critical && cx.syn_data.input != nullptr) {
    // The gain beyond what noise alone gives the same change.
    try {
      const std::size_t h0 = cx.seg.heldout_begin, n = cx.seg.rows;
      double before = cx.S_syn0;
      if (ext.effects.size() > 1) {
        Extension without = ext;
        without.effects.pop_back();
        const std::vector<double> z_without(fr.z.begin(), fr.z.begin() + static_cast<long>(off));
        before = total(weighted_ssr(replay(without.apply(base, z_without), cx.noisy_input, std::nullopt, false,
                                           cx.full_max_steps),
                                    cx.syn_data, h0, n));
        ++r.simulations;
      }
      const double after = total(weighted_ssr(replay(ext.apply(base, fr.z), cx.noisy_input, std::nullopt, false,
                                                     cx.full_max_steps),
                                              cx.syn_data, h0, n));
      ++r.simulations;
      r.noise_gain = before - after;
      if (r.noise_gain > 0) r.lr -= r.noise_gain;
    } catch (const std::exception&) {
    }
  }
  r.p_value = r.lr > 0 ? chi2_sf(r.lr, r.dof) : 1.0;
  const double n_train = static_cast<double>(cx.seg.train_rows * cx.data.channels.size());
  r.bic = r.train_cost + static_cast<double>(specs.size()) * std::log(n_train);
  r.delta_bic = r.bic - bic_prev;
  r.significant = r.lr > r.critical && r.lr >= cx.opt.min_gain * S_prev && r.delta_bic < 0 &&
                  r.heldout_cost < S_prev;
  // Does the candidate at the baseline's values change the model (a switch)?
  config::Params at_baseline = base;
  std::vector<double> baseline_values;
  for (const auto& sp : last->params) baseline_values.push_back(sp.x0);
  last->apply(at_baseline, baseline_values);
  const bool switches_on = config::to_toml(at_baseline) != config::to_toml(base);
  r.rejected = rejection(*last, r.params, std::vector<double>(fr.z.begin() + static_cast<long>(off), fr.z.end()),
                         switches_on);
  if (!r.rejected.empty()) r.significant = false;
  r.seconds = seconds_since(t0);
  return r;
}

}  // namespace


void Plan::progress(const std::string& line) const {
  if (opt.progress) opt.progress(fmt::format("[{:6.1f} s] {}", seconds_since(t_start), line));
}

namespace {

// Per channel: the difference estimate of the noise, the signal's RMS, and
// whether the data carry measurement noise at all; drops channels without
// noise of their own from noisy data. Returns the signal RMS per channel.
std::vector<double> first_floors(Plan& px) {
  auto& res = px.res;
  const std::size_t n = px.seg.rows;
  std::vector<double> scale(res.channels.size(), 0.0);  // signal RMS about its mean
  bool noise_free = true;
  // No transducer resolves 1e-6 of its signal (10 x the integrator's
  // relative tolerance): such an estimate is the numerical error of a
  // simulation's own output, not measurement noise.
  const double rel = std::max(kNoiseFreeRelative, kNumericalFactor * px.baseline.simulation.rtol);
  for (std::size_t c = 0; c < res.channels.size(); ++c) {
    const auto& meas = *px.data.measured[c];
    const auto r = residual(meas, px.base_trace.at(res.channels[c]), 0, n);
    const double s = noise_floor(meas, &r);
    const double mean = std::accumulate(meas.begin(), meas.end(), 0.0) / static_cast<double>(n);
    double acc = 0;
    for (double v : meas) acc += (v - mean) * (v - mean);
    scale[c] = std::sqrt(acc / static_cast<double>(n));
    // Judged on the displacement channels (the transducers every record
    // has); an acceleration's own fast content can keep its estimate up.
    const bool displacement = res.channels[c] == Channel::Xb || res.channels[c] == Channel::Xw;
    if (displacement && !(s <= rel * scale[c])) noise_free = false;
    if (std::getenv("QCAR_DIAGNOSE_DEBUG"))
      std::fprintf(stderr, "floor %s: %.3g of signal RMS %.3g\n", to_string(res.channels[c]).c_str(), s, scale[c]);
    px.data.sigma.push_back(s);
  }
  if (!noise_free) {
    // In noisy data a channel without noise of its own (a floor at numerical
    // precision: the spool position a rig computes from the command, say,
    // which the re-simulation reproduces exactly) has no noise model to judge
    // it by: it is not compared (its normalised residual would be 0/0).
    for (std::size_t c = res.channels.size(); c-- > 0;) {
      const double s = px.data.sigma[c];
      if (s > rel * scale[c] && std::isfinite(s)) continue;
      px.progress(fmt::format("channel {} carries no measurement noise (floor {:.3g} of signal RMS {:.3g}): not compared",
                              to_string(res.channels[c]), s, scale[c]));
      const auto at = static_cast<std::ptrdiff_t>(c);
      res.channels.erase(res.channels.begin() + at);
      px.data.channels.erase(px.data.channels.begin() + at);
      px.data.measured.erase(px.data.measured.begin() + at);
      px.data.sigma.erase(px.data.sigma.begin() + at);
      scale.erase(scale.begin() + at);
    }
  }
  res.noise_free = noise_free;
  return scale;
}

// Noise-free data: the floor is the numerical precision of the
// re-simulation, 10 x its relative tolerance of the signal (or the position
// tolerance); fits integrate at the set's own tolerance, not the coarser
// fitting one. The re-simulation's precision has a second part: the inputs
// between samples are reconstructed (Hermite with centred-difference
// slopes), not known. Its size is the change of the output under other
// valid reconstructions: fourth-order slopes (what a smooth input allows)
// and one-sided first-order ones (what a rough input, an ISO road whose
// slope is itself noise-driven, allows: there the higher order gains
// nothing). Twice the larger change is the floor. A road velocity the data
// carry (a vr column) leaves only the command's part.
void numerical_floor(Plan& px, const std::vector<double>& scale) {
  const auto& baseline = px.baseline;
  const plant::Mode mode = px.input.mode;
  const std::size_t n = px.seg.rows;
  ReplayInput alt = px.input;
  if (!alt.dxr_given) alt.dxr = fourth_order_slopes(alt.t, alt.xr);
  if (mode == plant::Mode::Active && !alt.hold_ua) alt.dua = fourth_order_slopes(alt.t, alt.ua);
  const Trace ta = replay(baseline, alt);
  ReplayInput alt1 = px.input;
  if (!alt1.dxr_given) alt1.dxr = backward_slopes(alt1.t, alt1.xr);
  if (mode == plant::Mode::Active && !alt1.hold_ua) alt1.dua = backward_slopes(alt1.t, alt1.ua);
  const Trace ta1 = replay(baseline, alt1);
  px.sims += 2;
  const double rtol = baseline.simulation.rtol;
  // The integrator's absolute tolerance of each channel's state.
  const plant::RigModel model(baseline, mode);
  const auto atol = model.abs_tolerances();
  const int b = model.body_index();
  auto channel_atol = [&](Channel ch) {
    switch (ch) {
      case Channel::Xb: return atol[static_cast<std::size_t>(b)];
      case Channel::Xw: return atol[static_cast<std::size_t>(b + 2)];
      case Channel::P1:
      case Channel::P2: return mode == plant::Mode::Active ? atol[1] : 0.0;
      case Channel::Fhyd: return mode == plant::Mode::Active ? baseline.actuator.area * atol[1] : 0.0;
      case Channel::Xs: return mode == plant::Mode::Active ? atol[0] : 0.0;
      case Channel::Ab: return 0.0;
    }
    return 0.0;
  };
  const auto& channels = px.res.channels;
  for (std::size_t c = 0; c < channels.size(); ++c) {
    const auto d = residual(ta.at(channels[c]), px.base_trace.at(channels[c]), 0, n);
    const auto d1 = residual(ta1.at(channels[c]), px.base_trace.at(channels[c]), 0, n);
    const double num = std::max({kNumericalFactor * rtol * scale[c], kNumericalFactor * channel_atol(channels[c]),
                                 2.0 * rms(d), 2.0 * rms(d1)});
    px.data.sigma[c] = std::max({px.data.sigma[c], num, 1e-300});
  }
  px.opt.fit.rtol = 0;
  px.progress("these data carry no measurement noise: the floor is the re-simulation's numerical precision");
}

// A coloured estimate must be one the residual can hold: a pole at the
// grid's end is not determined, and noise with more power than the whole
// residual (its low frequencies extrapolated from the band) is a model
// error's content in the band, not noise.
constexpr double kMaxShare = 1.1;
// Nor may a coloured level be more than this many times the white
// difference estimate (an AR(1) at 0.9 is about 4 times it, two poles at
// 0.6 about 6 times).
constexpr double kMaxColourGain = 8.0;
SensorNoise own_noise(const std::vector<double>& resid, double rate, const std::vector<double>* known) {
  SensorNoise own = sensor_noise(resid, rate, known);
  if (own.coloured && (own.rho >= 0.99 || own.std() > kMaxShare * rms(resid) ||
                       own.std() > kMaxColourGain * difference_noise_std(resid))) {
    const double band = own.band_lo_hz, evidence = own.evidence;
    own = SensorNoise{};
    own.band_lo_hz = band;
    own.evidence = evidence;
  }
  return own;
}

// The noise model of noisy data. Each sensor's own noise is white, or white
// plus AR(1) when the high band of its residual says so (stats.h,
// sensor_noise: a filtered transducer's noise is correlated in time). The
// measured road displacement drives the model with its own sensor noise,
// which the model passes on to every channel (stiffly to the actuator
// force), coloured by its dynamics. The residual the right model would
// leave is sampled: each channel's own noise plus the response to fresh
// road-sensor noise of xr's estimated level and colour (fixed seed). Its
// variance is the floor; an AR model fitted to it is the noise model that
// prewhitens every residual (ArModel), so that the likelihood ratio is
// chi-square and the whiteness test tests "noise", whatever its colour.
// Both displacement transducers' own noise from their baseline residuals
// (`known`: the road noise passed on to each), or white for both
// unless both are coloured: they are transducers of one kind, and colour
// in one alone is a model error's content in its band.
std::vector<SensorNoise> displacement_noise(const Plan& px, double rate,
                                            const std::vector<std::vector<double>>& known) {
  const auto& ch = px.res.channels;
  const std::size_t n = px.seg.rows;
  std::vector<SensorNoise> own(ch.size());
  if (!px.opt.noise_colour) return own;
  int displacement = 0, coloured = 0;
  for (std::size_t c = 0; c < ch.size(); ++c) {
    if (ch[c] != Channel::Xb && ch[c] != Channel::Xw) continue;
    ++displacement;
    own[c] = own_noise(residual(*px.data.measured[c], px.base_trace.at(ch[c]), 0, n), rate, &known[c]);
    if (own[c].coloured) ++coloured;
  }
  if (coloured < displacement)
    for (auto& o : own) o = SensorNoise{};
  return own;
}

// Fresh road-sensor noise on the measured road (fixed seed), in `noisy`,
// and the baseline's response to it. The road sensor's colour cannot be
// told from its own high band (the road's content reaches into it, and
// above it only the level shows): it is taken to be a transducer like the
// body's, with its noise's form (pole, order, white share), and only its
// level is fitted, on the band above max(25 Hz, rate/20); white at xr's
// difference estimate when the body's noise is white. The passed-on noise
// cannot be more than a displacement residual holds: if it is, the road's
// "colour" was its content, and the road sensor is taken white.
SensorNoise road_noise(Plan& px, double rate, std::mt19937_64& gen, ReplayInput& noisy, Trace& tn) {
  const auto& ch = px.res.channels;
  const std::size_t n = px.seg.rows;
  const double s_xr = noise_floor(px.input.xr);
  SensorNoise road;
  for (std::size_t c = 0; c < ch.size() && px.opt.noise_colour; ++c) {
    if (ch[c] != Channel::Xb) continue;
    const auto own = own_noise(residual(*px.data.measured[c], px.base_trace.at(ch[c]), 0, n), rate, nullptr);
    if (!own.coloured) continue;
    road = sensor_noise(px.input.xr, rate, nullptr, std::max(25.0, rate / 20), own.rho, own.order,
                        own.ar * own.ar / (own.std() * own.std()));
    if (road.std() > kMaxColourGain * s_xr) road = SensorNoise{};
  }
  const auto seed = gen;
  for (int attempt = 0; attempt < 2; ++attempt) {
    gen = seed;
    noisy = px.input;
    std::vector<double> dx(noisy.xr.size());
    if (road.coloured) {
      dx = sample_noise(road, dx.size(), gen);
    } else {
      road = SensorNoise{};
      std::normal_distribution<double> e(0.0, s_xr);
      for (auto& v : dx) v = e(gen);
      road.white = s_xr;
    }
    for (std::size_t i = 0; i < dx.size(); ++i) noisy.xr[i] += dx[i];
    // The same reconstruction as the baseline's, of noisier samples (slopes are linear in the samples).
    const auto d_slopes = hermite_slopes(noisy.t, dx);
    for (std::size_t i = 0; i < dx.size(); ++i) noisy.dxr[i] += d_slopes[i];
    tn = replay(px.baseline, noisy);
    ++px.sims;
    bool consistent = true;
    for (std::size_t c = 0; c < ch.size(); ++c) {
      if (ch[c] != Channel::Xb && ch[c] != Channel::Xw) continue;
      const auto& b = px.base_trace.at(ch[c]);
      if (rms(residual(tn.at(ch[c]), b, 0, n)) > kMaxShare * rms(residual(*px.data.measured[c], b, 0, n)))
        consistent = false;
    }
    if (consistent || !road.coloured) break;
    road = SensorNoise{};
  }
  px.progress(fmt::format("noise xr (road sensor): {}white {:.3g}{}", road.coloured ? "coloured: " : "", road.white,
                          road.coloured ? fmt::format(" + {} pole(s) at {:.3f}, {:.3g}", road.order, road.rho, road.ar)
                                        : ""));
  return road;
}

// The noise model of noisy data. Each displacement sensor's own noise is
// white, or white plus AR when the high band of its residual says so
// (stats.h, sensor_noise: a filtered transducer's noise is correlated in
// time); the other channels' residuals (pressures, the actuator force) are
// dominated by the road noise the stiff oil column passes on, which hides
// their own noise's form: they are taken white. The measured road
// displacement drives the model with its own sensor noise, which the model
// passes on to every channel, coloured by its dynamics. The residual the
// right model would leave is sampled: each channel's own noise plus the
// response to fresh road-sensor noise (road_noise). Its variance is the
// floor; an AR model fitted to it is the noise model that prewhitens every
// residual (ArModel), so that the likelihood ratio is chi-square and the
// whiteness test tests "noise", whatever its colour. The sample also makes
// the synthetic record the candidates' noise gain is measured on.
void noise_model(Plan& px) {
  auto& res = px.res;
  const std::size_t n = px.seg.rows;
  const double rate = 1.0 / px.m->step();
  std::mt19937_64 gen(20240611);
  ReplayInput noisy;
  Trace tn;
  const SensorNoise road = road_noise(px, rate, gen, noisy, tn);
  res.noise.push_back({"xr", road, 0.0, road.std(), 0});
  std::vector<std::vector<double>> prop(res.channels.size(), std::vector<double>(n));
  for (std::size_t c = 0; c < res.channels.size(); ++c)
    for (std::size_t i = 0; i < n; ++i) prop[c][i] = tn.at(res.channels[c])[i] - px.base_trace.at(res.channels[c])[i];
  auto own = displacement_noise(px, rate, prop);
  px.syn_measured.assign(res.channels.size(), std::vector<double>(n));
  std::normal_distribution<double> unit(0.0, 1.0);
  for (std::size_t c = 0; c < res.channels.size(); ++c) {
    const double p = rms(prop[c]);
    std::vector<double> sample(n);
    if (own[c].coloured) {
      const auto e = sample_noise(own[c], n, gen);
      for (std::size_t i = 0; i < n; ++i) sample[i] = e[i] + prop[c][i];
    } else {
      // The difference estimate of the floor already saw the fast part of
      // the passed-on noise: the white part is what remains of it.
      const double s_diff = px.data.sigma[c];
      const double d_prop = difference_noise_std(prop[c]);
      own[c].white = std::sqrt(std::max(s_diff * s_diff - d_prop * d_prop, 0.25 * s_diff * s_diff));
      for (std::size_t i = 0; i < n; ++i) sample[i] = own[c].white * unit(gen) + prop[c][i];
    }
    // The synthetic record: the baseline's output plus the sensor's own noise.
    const auto& b = px.base_trace.at(res.channels[c]);
    for (std::size_t i = 0; i < n; ++i) px.syn_measured[c][i] = b[i] + sample[i] - prop[c][i];
    px.data.sigma[c] = std::hypot(own[c].std(), p);
    const double s2 = px.data.sigma[c] * px.data.sigma[c];
    ArModel am = fit_ar(sample, kNoiseArOrder);
    if (am.a.empty()) am.innovation_var = s2;
    else am.innovation_var *= s2 / am.variance;
    res.noise.push_back({to_string(res.channels[c]), own[c], p, px.data.sigma[c], static_cast<int>(am.a.size())});
    px.progress(fmt::format("noise {}: {}white {:.3g}{}, passed on from the road sensor {:.3g}, floor {:.3g}, "
                            "prewhitening AR({})", to_string(res.channels[c]), own[c].coloured ? "coloured: " : "",
                            own[c].white,
                            own[c].coloured ? fmt::format(" + {} pole(s) at {:.3f}, {:.3g}", own[c].order, own[c].rho,
                                                          own[c].ar)
                                            : "",
                            p, px.data.sigma[c], am.a.size()));
    px.data.noise.push_back(std::move(am));
  }
  px.noisy_input = std::move(noisy);
  px.syn_data = px.data;
  px.syn_data.input = &px.noisy_input;
  for (std::size_t c = 0; c < res.channels.size(); ++c) px.syn_data.measured[c] = &px.syn_measured[c];
  px.S_syn0 = total(weighted_ssr(tn, px.syn_data, px.seg.heldout_begin, n));
}

// Budgets: a trial point may take 5 times the baseline's integrator steps -
// counted as at least 5 CVODE steps per row, which is what the integrated
// model typically takes: a linear baseline is solved exactly, one step per
// row, while its nonlinear extensions are integrated.
void set_budgets(Plan& px) {
  constexpr long kStepBudgetFactor = 5;
  constexpr long kTypicalStepsPerRow = 5;
  const std::size_t n = px.seg.rows;
  const long base_steps = std::max(px.base_trace.stats.steps, kTypicalStepsPerRow * static_cast<long>(n));
  px.data.max_steps = kStepBudgetFactor * static_cast<long>(static_cast<double>(base_steps) *
                                                            static_cast<double>(px.seg.train_rows) /
                                                            static_cast<double>(n)) +
                      10000;
  px.full_max_steps = kStepBudgetFactor * base_steps + 10000;
}

// The catalogue around the baseline, with the scales the data set.
void build_catalogue(Plan& px) {
  const auto& m = *px.m;
  const std::size_t n = px.seg.rows;
  DataScales sc;
  sc.step = m.step();
  const auto& xb = m.col("xb");
  const auto& xw = m.col("xw");
  for (std::size_t i = 0; i < n; ++i) sc.max_travel = std::max(sc.max_travel, std::abs(xw[i] - xb[i]));
  if (px.input.mode == plant::Mode::Active) {
    for (double u : px.input.ua) sc.max_ua = std::max(sc.max_ua, std::abs(u));
    const auto& f = m.has("fhyd") ? m.col("fhyd") : px.base_trace.at(Channel::Fhyd);
    for (double v : f) sc.max_fhyd = std::max(sc.max_fhyd, std::abs(v));
    const auto& xs = m.has("xs") ? m.col("xs") : px.base_trace.at(Channel::Xs);
    for (double v : xs) sc.max_xs = std::max(sc.max_xs, std::abs(v));
  }
  px.catalogue = catalogue(px.baseline, px.input.mode, sc);
  const auto& only = px.opt.only;
  if (!only.empty())
    std::erase_if(px.catalogue,
                  [&](const Candidate& c) { return std::find(only.begin(), only.end(), c.name) == only.end(); });
  // Noise-free data that the baseline reproduces to numerical precision:
  // there is nothing a candidate could explain (any "improvement" would be
  // a fit to the integrator's rounding).
  px.numerically_exact = px.res.noise_free && at_floor(px.res.baseline, px.opt, true);
  if (px.numerically_exact) {
    px.progress("the baseline reproduces these noise-free data to numerical precision: no candidate is fitted");
    px.catalogue.clear();
  }
}

}  // namespace

std::unique_ptr<Plan> plan_diagnosis(const recorder::MeasuredData& m, plant::Mode mode, const config::Params& baseline,
                                     const Options& opt) {
  auto plan = std::make_unique<Plan>();
  Plan& px = *plan;
  px.t_start = Clock::now();
  if (!(opt.train_fraction > 0.2 && opt.train_fraction < 0.9))
    throw InputError(fmt::format("train fraction {} is outside (0.2, 0.9)", opt.train_fraction));
  px.m = &m;
  px.opt = opt;
  px.baseline = baseline;
  px.input = make_replay_input(m, mode);
  const std::size_t n = px.input.t.size();
  const double duration = px.input.t.back() - px.input.t.front();
  constexpr std::size_t kMinRows = 500;
  constexpr double kMinDuration = 2.0;  // [s] one held-out second sees at least one body period
  if (n < kMinRows || duration < kMinDuration)
    throw InputError(fmt::format("{}: {} rows over {:.3g} s are too short to split into a training and a "
                                 "held-out segment (need at least {} rows and {} s)",
                                 m.origin, n, duration, kMinRows, kMinDuration));
  px.seg.rows = n;
  px.seg.train_rows = static_cast<std::size_t>(std::floor(opt.train_fraction * static_cast<double>(n)));
  px.seg.heldout_begin = px.seg.train_rows;
  px.seg.train_end_s = px.input.t[px.seg.train_rows - 1];
  px.seg.heldout_begin_s = px.input.t[px.seg.heldout_begin];
  px.seg.heldout_end_s = px.input.t.back();

  Result& res = px.res;
  res.mode = mode;
  res.input = m.origin;
  res.baseline_params = baseline;
  res.segment = px.seg;
  res.channels = compared_channels(m, mode);
  px.data.input = &px.input;
  px.data.channels = res.channels;
  px.data.train_rows = px.seg.train_rows;
  for (Channel c : res.channels) px.data.measured.push_back(&measured_channel(m, c));

  px.progress(fmt::format("{}: {} rows at {:.4g} Hz, mode {}, {} channels; baseline simulation", m.origin, n,
                          1 / m.step(), plant::to_string(mode), res.channels.size()));
  px.base_trace = replay(baseline, px.input, std::nullopt, true);
  ++px.sims;
  const auto scale = first_floors(px);
  if (res.noise_free) numerical_floor(px, scale);
  else noise_model(px);
  set_budgets(px);
  res.baseline = summarise(px, px.base_trace);
  res.regions = regions(px, px.base_trace, baseline);
  px.S0 = total(weighted_ssr(px.base_trace, px.data, px.seg.heldout_begin, n));
  px.bic0 = total(weighted_ssr(px.base_trace, px.data, 0, px.seg.train_rows));
  for (const auto& s : res.baseline) px.rms0.push_back(s.rms_heldout);
  for (const auto& s : res.baseline)
    px.progress(fmt::format("baseline {}: held-out RMS {:.4g} {} = {:.3g} x noise floor {:.4g}, Ljung-Box p {:.3g}",
                            to_string(s.channel), s.rms_heldout, unit_of(s.channel), s.ratio, s.noise_floor,
                            s.whiteness.p_value));
  build_catalogue(px);
  return plan;
}

std::vector<CandidateReport> fit_candidates(Plan& px) {
  const auto& cat = px.catalogue;
  std::vector<CandidateReport> round1;
  for (std::size_t i = 0; i < cat.size(); ++i) {
    Extension ext;
    ext.effects = {&cat[i]};
    auto r = judge(px, px.baseline, ext, cat[i].starts, px.S0, px.bic0, px.rms0, 1);
    px.sims += r.simulations;
    r.evidence = evidence(r, px.res);
    px.progress(fmt::format("candidate {}/{} {}: held-out gain {:.2f} %, LR {:.4g}{} ({} simulations, {:.1f} s){}",
                            i + 1, cat.size(), r.name, r.gain_pct, r.lr, r.significant ? " significant" : "",
                            r.simulations, r.seconds, r.rejected.empty() ? "" : "; " + r.rejected));
    round1.push_back(std::move(r));
  }
  std::vector<std::size_t> order(cat.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return round1[a].heldout_cost < round1[b].heldout_cost; });
  px.res.candidates.clear();
  for (std::size_t i : order) px.res.candidates.push_back(round1[i]);
  return round1;
}

namespace {

// The extended model passes the road sensor's noise on in its own way: a
// stuck body breaks away a little earlier or later as the noise moves the
// force across its breakaway, and each such transition leaves a residual
// the baseline's noise model never saw. The extended model's floor is its
// own: the same road-sensor noise sample replayed through it, beside each
// sensor's own noise, where that passes on more than the baseline does.
// Null when it does not (or for noise-free data).
constexpr double kMaxFloorOverResidual = 2.0;

std::unique_ptr<FitData> extended_noise(Plan& px, const config::Params& params, const Trace& ext) {
  if (px.syn_data.input == nullptr) return nullptr;
  Trace te;
  try {
    te = replay(params, px.noisy_input, std::nullopt, false, px.full_max_steps);
    ++px.sims;
  } catch (const std::exception&) {
    return nullptr;
  }
  auto d = std::make_unique<FitData>(px.data);
  bool raised = false;
  const std::size_t n = px.seg.rows;
  for (std::size_t c = 0; c < d->channels.size(); ++c) {
    const Channel ch = d->channels[c];
    const auto prop = residual(te.at(ch), ext.at(ch), 0, n);
    const double own = c + 1 < px.res.noise.size() ? px.res.noise[c + 1].sensor.std() : 0.0;
    const double sigma = std::hypot(own, rms(prop));
    if (!(sigma > px.data.sigma[c])) continue;
    // A floor far above what the extended model's residual holds is not
    // this record's noise (the replay's breakaways wander more than the
    // data's): the baseline's noise model stands.
    const double held = rms(residual(*px.data.measured[c], ext.at(ch), 0, n));
    if (sigma > kMaxFloorOverResidual * held) return nullptr;
    std::vector<double> sample(n);
    for (std::size_t i = 0; i < n; ++i) sample[i] = px.syn_measured[c][i] - px.base_trace.at(ch)[i] + prop[i];
    ArModel am = fit_ar(sample, kNoiseArOrder);
    if (am.a.empty()) am.innovation_var = sigma * sigma;
    else am.innovation_var *= sigma * sigma / am.variance;
    px.progress(fmt::format("extended model: {} passes on {:.3g} of the road sensor's noise (baseline {:.3g}): "
                            "its floor {:.3g}", to_string(ch), rms(prop),
                            c + 1 < px.res.noise.size() ? px.res.noise[c + 1].passed_on : 0.0, sigma));
    d->sigma[c] = sigma;
    d->noise[c] = std::move(am);
    raised = true;
  }
  return raised ? std::move(d) : nullptr;
}

}  // namespace

namespace {

// Look-alikes: forms the data can make indistinguishable. The dead zone
// acts on the voltage before the spool's lag, the overlap on the spool
// after it: only a record that excites the lag tells them apart.
const std::vector<std::pair<std::string, std::string>> kLookAlikes = {{"valve_deadband", "spool_overlap"}};

std::string look_alike_of(const std::string& name) {
  for (const auto& [a, b] : kLookAlikes) {
    if (name == a) return b;
    if (name == b) return a;
  }
  return {};
}

}  // namespace

namespace {

// Forward selection and backward elimination over the round-1 results.
class Selector {
 public:
  Selector(Plan& px, const std::vector<CandidateReport>& round1)
      : px_(px), cat_(px.catalogue), round1_(round1), used_(px.catalogue.size(), 0) {
    sel_.S = px.S0;
    sel_.bic = px.bic0;
    sel_.rms = px.rms0;
    order_.resize(cat_.size());
    std::iota(order_.begin(), order_.end(), 0);
    std::stable_sort(order_.begin(), order_.end(), [&](std::size_t a, std::size_t b) {
      return round1_[a].heldout_cost < round1_[b].heldout_cost;
    });
  }

  Selection run() {
    forward();
    swap_look_alikes();
    backward();
    drop_implausible_single();
    return sel_;
  }

 private:
  Plan& px_;
  const std::vector<Candidate>& cat_;
  const std::vector<CandidateReport>& round1_;
  std::vector<char> used_;
  std::vector<std::size_t> order_;
  Selection sel_;

  std::vector<CandidateReport>& causes() { return px_.res.causes; }
  void refresh_evidence() {
    for (auto& cause : causes()) cause.evidence = evidence(cause, px_.res);
  }
  // One form per cause: choosing a candidate also retires the other forms of
  // the same effect, and its look-alike, which are not stacked on it (the
  // look-alike may take its place: swap_look_alikes).
  void use(std::size_t i) {
    const std::string alike = look_alike_of(cat_[i].name);
    for (std::size_t j = 0; j < cat_.size(); ++j)
      if (cat_[j].name == cat_[i].name || cat_[j].name == alike) used_[j] = 1;
  }
  // A chosen cause with a look-alike is refitted with the look-alike in its
  // place, jointly with the other causes: with the other effects in the
  // model the two part (the dead zone before the spool's lag, the overlap
  // after it), though alone both absorbed the others' misfit alike. The
  // better one by more than the noise's variability (chi2 at the
  // significance level, 1 dof) is kept; a closer call is a tie, reported.
  void swap_look_alikes() {
    const double crit = chi2_isf(px_.opt.alpha, 1);
    for (std::size_t j = 0; j < sel_.chosen.effects.size(); ++j) {
      const std::string alike = look_alike_of(sel_.chosen.effects[j]->name);
      if (alike.empty() || sel_.chosen.effects.size() < 2) continue;
      std::size_t k = cat_.size();
      for (std::size_t q = 0; q < cat_.size(); ++q)
        if (cat_[q].name == alike && round1_[q].failure.empty()) k = q;
      if (k == cat_.size()) continue;
      Extension alt;
      std::vector<double> z0;
      std::size_t off = 0;
      for (std::size_t q = 0; q < sel_.chosen.effects.size(); ++q) {
        const std::size_t np = sel_.chosen.effects[q]->params.size();
        if (q != j) {
          alt.effects.push_back(sel_.chosen.effects[q]);
          z0.insert(z0.end(), sel_.z.begin() + static_cast<long>(off), sel_.z.begin() + static_cast<long>(off + np));
        }
        off += np;
      }
      alt.effects.push_back(&cat_[k]);
      z0.insert(z0.end(), round1_[k].z.begin(), round1_[k].z.end());
      auto r = judge(px_, px_.baseline, alt, {z0}, sel_.S, sel_.bic, sel_.rms, 0);
      px_.sims += r.simulations;
      const double d = sel_.S - r.heldout_cost;
      px_.progress(fmt::format("look-alike: {} in place of {}: held-out cost {:.6g} vs {:.6g}", alike,
                               sel_.chosen.effects[j]->name, r.heldout_cost, sel_.S));
      if (std::abs(d) < crit) {
        px_.res.ties.push_back(fmt::format("{} and {} fit the held-out data alike with the other causes "
                                           "(costs {:.6g} and {:.6g}, within the noise's variability {:.3g}): "
                                           "these data do not tell them apart",
                                           sel_.chosen.effects[j]->name, alike, sel_.S, r.heldout_cost, crit));
        continue;
      }
      if (d < 0 || !r.rejected.empty() || r.z.size() != alt.specs().size()) continue;
      px_.progress(fmt::format("look-alike: {} replaces {}", alike, sel_.chosen.effects[j]->name));
      sel_.chosen = alt;
      sel_.z = r.z;
      sel_.S = r.heldout_cost;
      sel_.bic = r.bic;
      sel_.rms = r.rms_after;
      causes().erase(causes().begin() + static_cast<long>(j));
      r.heldout_cost_before = px_.S0;
      causes().push_back(r);
      take_refit(r.std_errors);
      refresh_evidence();
      --j;  // the next cause moved into place j (unsigned wrap-around at 0 is well defined)
    }
  }
  // The chosen effects were refitted jointly: their causes take the values
  // of the joint fit and its standard errors.
  void take_refit(const std::vector<double>& std_errors) {
    std::size_t off = 0;
    const auto vals = sel_.chosen.values(sel_.z);
    for (auto& cause : causes())
      for (auto& p : cause.params) {
        p.std_error = std_errors[off];
        p.value = vals[off++];
      }
  }
  // Continues the fit of the model so far from where it stopped, so that a
  // later effect is credited only with what it adds, not with the earlier
  // effects' unfinished convergence.
  bool polish_once(int round) {
    FitOptions longer = px_.opt.fit;
    longer.max_iterations = 2 * px_.opt.fit.max_iterations;
    auto r = judge(px_, px_.baseline, sel_.chosen, {sel_.z}, px_.S0, px_.bic0, px_.rms0, round, &longer);
    px_.sims += r.simulations;
    if (r.heldout_cost >= sel_.S || r.z.size() != sel_.z.size()) return false;
    // A refinement that takes a value out of its plausible range is not taken.
    const auto specs = sel_.chosen.specs();
    for (std::size_t j = 0; j < specs.size(); ++j)
      if (specs[j].plausible(sel_.z[j]) && !specs[j].plausible(r.z[j])) return false;
    const bool material = r.heldout_cost < (1 - px_.opt.min_gain) * sel_.S;
    sel_.z = r.z;
    sel_.S = r.heldout_cost;
    sel_.bic = r.bic;
    sel_.rms = r.rms_after;
    take_refit(r.std_errors);
    // The last cause's figures are those of the model so far.
    auto& last = causes().back();
    last.heldout_cost = r.heldout_cost;
    last.rms_after = r.rms_after;
    last.gain_pct = 100 * (1 - std::sqrt(r.heldout_cost / last.heldout_cost_before));
    last.lr = last.heldout_cost_before - r.heldout_cost;
    last.p_value = last.lr > 0 ? chi2_sf(last.lr, last.dof) : 1.0;
    last.simulations += r.simulations;
    refresh_evidence();
    px_.progress(fmt::format("refined {} (held-out gain of the model so far {:.2f} %)",
                             fmt::join(sel_.chosen.names(), " + "), 100 * (1 - std::sqrt(sel_.S / px_.S0))));
    return material;
  }
  // Refines while it still gains materially (at most three times).
  void polish(int round) {
    for (int k = 0; k < 3 && polish_once(round); ++k) {
    }
  }
  // The model so far already leaves a white residual at the noise floor:
  // nothing is left for a further effect to explain.
  bool done() {
    const config::Params p = sel_.chosen.apply(px_.baseline, sel_.z);
    const Trace tr = replay(p, px_.input, std::nullopt, false, px_.full_max_steps);
    ++px_.sims;
    return at_floor(summarise(px_, tr, extended_noise(px_, p, tr).get()), px_.opt, px_.res.noise_free);
  }
  // The joint refit must keep the causes already chosen plausible:
  // otherwise the new one only helps an implausible model.
  void check_joint_plausible(CandidateReport& t, const Extension& ext) const {
    if (!t.significant || t.z.size() != ext.specs().size()) return;
    const auto sp = ext.specs();
    for (std::size_t j = 0; j < sel_.z.size(); ++j)
      if (!sp[j].plausible(t.z[j])) {
        t.significant = false;
        t.rejected = fmt::format("not a finding: the joint refit puts {} out of its plausible range", sp[j].name);
        return;
      }
  }
  // One later round: every unused effect that helped alone (also one whose
  // lone fit was no finding - a value out of range absorbing another
  // effect's misfit) refitted jointly with the model so far; the best is
  // added when significant. False when none is.
  bool add_round(int round) {
    // Those that helped alone first, then the others: an effect whose lone
    // fit absorbed another's misfit (friction beside an overlapped spool)
    // may only show beside the right first cause.
    std::vector<std::size_t> next;
    for (int pass = 0; pass < 2; ++pass)
      for (std::size_t i : order_) {
        const bool helped = round1_[i].significant || (!round1_[i].rejected.empty() && round1_[i].lr > round1_[i].critical);
        if (!used_[i] && helped == (pass == 0) && round1_[i].failure.empty() &&
            static_cast<int>(next.size()) < px_.opt.round2_candidates)
          next.push_back(i);
      }
    if (next.empty()) return false;
    std::vector<CandidateReport> trial(next.size());
    for (std::size_t k = 0; k < next.size(); ++k) {
      const std::size_t i = next[k];
      Extension ext = sel_.chosen;
      ext.effects.push_back(&cat_[i]);
      std::vector<double> s1 = sel_.z;
      s1.insert(s1.end(), round1_[i].z.begin(), round1_[i].z.end());
      std::vector<std::vector<double>> starts = {s1};
      // A lone fit that was no finding may sit far from where the effect is
      // beside the model so far: its own start grid is scanned too.
      if (!round1_[i].significant)
        for (const auto& g : cat_[i].starts) {
          std::vector<double> sg = sel_.z;
          sg.insert(sg.end(), g.begin(), g.end());
          starts.push_back(std::move(sg));
        }
      trial[k] = judge(px_, px_.baseline, ext, starts, sel_.S, sel_.bic, sel_.rms, round);
      px_.sims += trial[k].simulations;
      check_joint_plausible(trial[k], ext);
      px_.progress(fmt::format("round {}: + {}: held-out gain {:.2f} %, LR {:.4g}{}", round, cat_[i].name,
                               trial[k].gain_pct, trial[k].lr, trial[k].significant ? " significant" : ""));
    }
    std::size_t best = 0;
    for (std::size_t k = 1; k < trial.size(); ++k)
      if (trial[k].heldout_cost < trial[best].heldout_cost) best = k;
    if (!trial[best].significant) return false;
    const std::size_t i = next[best];
    sel_.chosen.effects.push_back(&cat_[i]);
    sel_.z = trial[best].z;
    use(i);
    sel_.S = trial[best].heldout_cost;
    sel_.bic = trial[best].bic;
    sel_.rms = trial[best].rms_after;
    trial[best].evidence = evidence(trial[best], px_.res);
    take_refit(trial[best].std_errors);  // the earlier effects were refitted jointly
    refresh_evidence();
    causes().push_back(trial[best]);
    px_.progress(fmt::format("selected {} (held-out gain {:.2f} %)", cat_[i].name, trial[best].gain_pct));
    polish(round);
    return true;
  }
  // The best significant candidate first (a better fit that is no finding -
  // an implausible value - does not stop the search), then later rounds.
  void forward() {
    std::size_t first = order_.size();
    for (std::size_t k = 0; k < order_.size() && first == order_.size(); ++k)
      if (round1_[order_[k]].significant) first = k;
    if (first == order_.size()) return;
    const std::size_t b = order_[first];
    sel_.chosen.effects = {&cat_[b]};
    sel_.z = round1_[b].z;
    use(b);
    sel_.S = round1_[b].heldout_cost;
    sel_.bic = round1_[b].bic;
    sel_.rms = round1_[b].rms_after;
    causes().push_back(round1_[b]);
    px_.progress(fmt::format("selected {} (held-out gain {:.2f} %)", cat_[b].name, round1_[b].gain_pct));
    polish(0);
    for (int round = 2; round <= px_.opt.max_effects; ++round) {
      if (done()) {
        px_.progress("the model so far is at the noise floor: forward selection stops");
        break;
      }
      if (!add_round(round)) break;
    }
  }
  struct Without {
    bool ok = false;
    FitResult fit;
    double S = 0;
    std::vector<double> rms;
  };
  // The chosen model refitted without effect j (the others free to take its share).
  Without refit_without(std::size_t j, const std::vector<std::size_t>& off) {
    Without w;
    Extension without;
    std::vector<double> z0;
    for (std::size_t q = 0; q < sel_.chosen.effects.size(); ++q)
      if (q != j) {
        without.effects.push_back(sel_.chosen.effects[q]);
        z0.insert(z0.end(), sel_.z.begin() + static_cast<long>(off[q]), sel_.z.begin() + static_cast<long>(off[q + 1]));
      }
    w.fit = fit_extension(px_.baseline, without, px_.data, {z0}, px_.opt.fit);
    px_.sims += w.fit.simulations;
    if (!w.fit.ok) return w;
    try {
      const Trace tw = replay(without.apply(px_.baseline, w.fit.z), px_.input, std::nullopt, false, px_.full_max_steps);
      ++px_.sims;
      const std::size_t h0 = px_.seg.heldout_begin, n = px_.seg.rows;
      w.S = total(weighted_ssr(tw, px_.data, h0, n));
      for (std::size_t c = 0; c < px_.res.channels.size(); ++c)
        w.rms.push_back(rms(residual(*px_.data.measured[c], tw.at(px_.res.channels[c]), h0, n)));
    } catch (const std::exception&) {
      return w;
    }
    w.ok = true;
    return w;
  }
  // After a first cause of the wrong form, later ones may only absorb its
  // misfit. Every cause must stay significant in the final joint model:
  // refit the model without each one, and drop the least significant while
  // it is not (or while a joint refit put a value out of its plausible
  // range), then test again.
  void backward() {
    constexpr double kInf = std::numeric_limits<double>::infinity();
    while (sel_.chosen.effects.size() >= 2) {
      const auto& effects = sel_.chosen.effects;
      std::vector<std::size_t> off(effects.size() + 1, 0);
      for (std::size_t j = 0; j < effects.size(); ++j) off[j + 1] = off[j] + effects[j]->params.size();
      std::size_t drop = effects.size();
      double drop_score = kInf;
      Without drop_w;
      for (std::size_t j = 0; j < effects.size(); ++j) {
        const Candidate& cj = *effects[j];
        bool plausible = true;
        for (std::size_t q = 0; q < cj.params.size(); ++q) plausible = plausible && cj.params[q].plausible(sel_.z[off[j] + q]);
        Without w = refit_without(j, off);
        if (!w.ok) continue;
        const double lr = w.S - sel_.S;
        const double crit = chi2_isf(px_.opt.alpha, cj.dof());
        const bool significant = lr > crit && lr >= px_.opt.min_gain * w.S;
        px_.progress(fmt::format("backward elimination: without {}: LR {:.4g} vs critical {:.3g}{}{}", cj.name, lr, crit,
                                 significant ? " (stays)" : " (not significant)", plausible ? "" : ", implausible values"));
        const double score = !plausible ? -kInf : (significant ? kInf : lr / crit);
        if (score < drop_score) {
          drop_score = score;
          drop = j;
          drop_w = std::move(w);
        }
      }
      if (drop == effects.size() || drop_score == kInf) break;
      const std::string name = effects[drop]->name;
      sel_.chosen.effects.erase(sel_.chosen.effects.begin() + static_cast<long>(drop));
      causes().erase(causes().begin() + static_cast<long>(drop));
      px_.res.eliminated.push_back(name);
      sel_.z = drop_w.fit.z;
      sel_.S = drop_w.S;
      sel_.rms = drop_w.rms;
      take_refit(drop_w.fit.std_errors);
      refresh_evidence();
      px_.progress(fmt::format("backward elimination removed {}: {}", name,
                               drop_score == -kInf ? "its values in the joint model are implausible"
                                                   : "not significant in the joint model"));
    }
  }
  // A single remaining cause whose joint refit left its plausible range is no finding either.
  void drop_implausible_single() {
    if (sel_.chosen.effects.size() != 1) return;
    const Candidate& c0 = *sel_.chosen.effects[0];
    bool plausible = true;
    for (std::size_t q = 0; q < c0.params.size(); ++q) plausible = plausible && c0.params[q].plausible(sel_.z[q]);
    if (plausible) return;
    px_.res.eliminated.push_back(c0.name);
    causes().clear();
    sel_.chosen.effects.clear();
    sel_.z.clear();
    px_.progress(fmt::format("{}: the fitted values are implausible; not a finding", c0.name));
  }
};

std::string describe(const std::vector<ChannelSummary>& s) {
  std::vector<std::string> parts;
  for (const auto& c : s)
    parts.push_back(fmt::format("{} {:.3g} x floor, structured fraction {:.2f}, Ljung-Box p {:.2g} (prewhitened)",
                                to_string(c.channel), c.ratio, c.whiteness.structured_fraction, c.whiteness.p_value));
  return fmt::format("{}", fmt::join(parts, "; "));
}

}  // namespace

Selection select_effects(Plan& px, const std::vector<CandidateReport>& round1) {
  px.res.causes.clear();
  px.res.eliminated.clear();
  px.res.ties.clear();
  return Selector(px, round1).run();
}

namespace {


const CandidateReport* round1_of(const std::vector<CandidateReport>& candidates, const std::string& name) {
  const CandidateReport* best = nullptr;
  for (const auto& c : candidates)
    if (c.name == name && c.failure.empty() && (best == nullptr || c.heldout_cost < best->heldout_cost)) best = &c;
  return best;
}

// Causes whose look-alike fitted alone as well, within the noise's variability.
std::vector<std::string> look_alike_ties(const Result& res, double alpha) {
  std::vector<std::string> out;
  const double crit = chi2_isf(alpha, 1);
  for (const auto& cause : res.causes)
    {
      const std::string other = look_alike_of(cause.name);
      if (other.empty()) continue;
      const CandidateReport* mine = round1_of(res.candidates, cause.name);
      const CandidateReport* alike = round1_of(res.candidates, other);
      if (mine == nullptr || alike == nullptr || !alike->rejected.empty()) continue;
      const double d = alike->heldout_cost - mine->heldout_cost;
      if (std::abs(d) < crit)
        out.push_back(fmt::format("{} and {} fit the held-out data alike (costs {:.6g} and {:.6g}, within the "
                                  "noise's variability {:.3g}): these data do not tell them apart",
                                  cause.name, other, mine->heldout_cost, alike->heldout_cost, crit));
    }
  return out;
}

}  // namespace

Result judge_result(Plan& px, const Selection& sel) {
  Result& res = px.res;
  const config::Params& baseline = px.baseline;
  const std::size_t n = px.seg.rows;
  res.extended_params = sel.chosen.effects.empty() ? baseline : sel.chosen.apply(baseline, sel.z);
  res.extended_effects = sel.chosen.names();
  if (!sel.chosen.effects.empty()) {
    res.extended_params.source = fmt::format("qcar diagnose {} (extended: {})", px.m->origin,
                                             fmt::join(res.extended_effects, ", "));
    res.extended_trace = replay(res.extended_params, px.input, std::nullopt, true);
    ++px.sims;
  } else {
    res.extended_trace = px.base_trace;
  }
  res.extended = summarise(
      px, res.extended_trace,
      sel.chosen.effects.empty() ? nullptr : extended_noise(px, res.extended_params, res.extended_trace).get());
  res.baseline_heldout_cost = px.S0;
  res.extended_heldout_cost = total(weighted_ssr(res.extended_trace, px.data, px.seg.heldout_begin, n));
  if (res.causes.empty()) {
    if (px.numerically_exact) {
      res.verdict = Verdict::NothingMissing;
      res.summary = "nothing is missing: these data carry no measurement noise: residuals are at numerical "
                    "precision (" + describe(res.baseline) + ")";
    } else if (at_floor(res.baseline, px.opt, res.noise_free)) {
      res.verdict = Verdict::NothingMissing;
      res.summary = "nothing is missing: the baseline residual is white and at the noise floor (" +
                    describe(res.baseline) + "), and no candidate effect improves the held-out fit significantly";
    } else {
      res.verdict = Verdict::Unexplained;
      res.summary = "unexplained: the baseline residual is structured or above the noise floor (" +
                    describe(res.baseline) + ") but no candidate effect of the catalogue improves the held-out fit "
                    "significantly";
      res.remaining = describe(res.baseline);
    }
  } else {
    const bool ok = at_floor(res.extended, px.opt, res.noise_free);
    res.verdict = ok ? Verdict::Explained : Verdict::Unexplained;
    res.summary = fmt::format("{}: {} (held-out normalised RMS gain {:.1f} %); extended model: {}",
                              ok ? "explained" : "unexplained", fmt::join(res.extended_effects, " + "),
                              100 * (1 - std::sqrt(res.extended_heldout_cost / px.S0)), describe(res.extended));
    if (!ok)
      res.remaining = "the extended model still leaves a structured residual or one above the noise floor: " +
                      describe(res.extended);
  }
  // A lone cause's look-alike was only ever compared with it alone (round 1).
  if (res.causes.size() == 1)
    for (auto& t : look_alike_ties(res, px.opt.alpha)) res.ties.push_back(std::move(t));
  for (const auto& t : res.ties) res.summary += "; tie: " + t;
  res.t = px.input.t;
  res.measured.clear();
  for (const auto* v : px.data.measured) res.measured.push_back(*v);
  res.baseline_trace = px.base_trace;
  res.simulations = px.sims;
  res.seconds = seconds_since(px.t_start);
  px.progress(fmt::format("verdict {} after {} simulations", to_string(res.verdict), res.simulations));
  return res;
}

Result run_diagnosis(const recorder::MeasuredData& m, plant::Mode mode, const config::Params& baseline,
                     const Options& opt) {
  auto plan = plan_diagnosis(m, mode, baseline, opt);
  const auto round1 = fit_candidates(*plan);
  const Selection sel = select_effects(*plan, round1);
  return judge_result(*plan, sel);
}

}  // namespace qcar::diagnose
