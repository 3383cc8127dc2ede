// HTML report with inline SVG plots of qcar::report (see report.h).
#include "qcar/diagnose/report.h"

#include <cmath>
#include <sstream>

#include <fmt/format.h>

#include "qcar/report/plot.h"

namespace qcar::diagnose {
namespace {

std::string html_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

std::vector<double> test_lags(const ResidualTest& t) {
  std::vector<double> x;
  for (std::size_t k = 0; k < t.values.size(); ++k) x.push_back(t.min_lag + static_cast<double>(k));
  return x;
}

// One residual test of a channel, baseline and extended, with its 99 % band.
std::string residual_test_plot(const std::string& id, const std::string& title, const ResidualTest& b,
                               const ResidualTest* e) {
  namespace rp = qcar::report;
  rp::Plot p(id, title);
  p.x({"lag", "samples"}).y({"correlation", ""}).size(480, 260);
  rp::Series sb;
  sb.name = "baseline";
  sb.x = test_lags(b);
  sb.y = b.values;
  sb.kind = rp::Kind::Points;
  sb.color = "#d62728";
  sb.width = 2.5;
  p.add(sb);
  if (e != nullptr) {
    rp::Series se = sb;
    se.name = "extended";
    se.x = test_lags(*e);
    se.y = e->values;
    se.color = "#1f77b4";
    p.add(se);
  }
  p.hline(rp::HLine(b.bound99, "99 %", "#555555"));
  p.hline(rp::HLine(-b.bound99, "", "#555555"));
  return p.svg();
}

// The two residual tests (whiteness, independence of the inputs) of every
// channel, and the noise model they are judged against.
std::string residual_tests_section(const Result& r) {
  const bool has_ext = !r.extended_effects.empty();
  std::ostringstream h;
  h << "<h2 id=\"residual-tests\">Residual tests</h2>\n<p>Both on the held-out residual prewhitened by the noise "
       "model (so that, if the model is right, it is white and independent of the inputs, and the 99 % band "
       "+-2.576/sqrt(n) holds whatever the input's colour): the <b>whiteness</b> test (its autocorrelation) and the "
       "<b>independence</b> test (its cross-correlation with each input's increments; a peak at lag k &gt; 0 means "
       "an effect of that input k samples back is missing from the model, at k &lt; 0 the residual leads the "
       "input: feedback).</p>\n<table><tr><th>channel</th><th>test</th><th>lags outside the band, baseline</th>"
       "<th>extended</th><th>peak baseline (lag)</th><th>peak extended (lag)</th></tr>\n";
  for (std::size_t c = 0; c < r.baseline.size(); ++c) {
    const auto& b = r.baseline[c];
    const ChannelSummary* e = has_ext && c < r.extended.size() ? &r.extended[c] : nullptr;
    auto row = [&](const std::string& name, const ResidualTest& tb, const ResidualTest* te) {
      h << fmt::format("<tr><td class=\"l\">{}</td><td class=\"l\">{}</td><td>{} of {}</td><td>{}</td>"
                       "<td>{:.3f} ({})</td><td>{}</td></tr>\n",
                       to_string(b.channel), html_escape(name), tb.outside, tb.values.size(),
                       te ? std::to_string(te->outside) : "-", tb.peak, tb.peak_lag,
                       te ? fmt::format("{:.3f} ({})", te->peak, te->peak_lag) : "-");
    };
    row("whiteness", b.autocorrelation, e ? &e->autocorrelation : nullptr);
    for (std::size_t k = 0; k < b.independence.size(); ++k)
      row("independence of " + b.independence[k].input, b.independence[k],
          e && k < e->independence.size() ? &e->independence[k] : nullptr);
  }
  h << "</table>\n";
  for (std::size_t c = 0; c < r.baseline.size(); ++c) {
    const auto& b = r.baseline[c];
    const ChannelSummary* e = has_ext && c < r.extended.size() ? &r.extended[c] : nullptr;
    const std::string name = to_string(b.channel);
    h << "<div class=\"plot\">"
      << residual_test_plot("diag-" + name + "-whiteness", name + ": autocorrelation of the residual (whiteness)",
                            b.autocorrelation, e ? &e->autocorrelation : nullptr)
      << "</div>\n";
    for (std::size_t k = 0; k < b.independence.size(); ++k) {
      const auto& t = b.independence[k];
      h << "<div class=\"plot\">"
        << residual_test_plot("diag-" + name + "-xcorr-" + t.input,
                              name + ": cross-correlation with " + t.input + " (independence)", t,
                              e && k < e->independence.size() ? &e->independence[k] : nullptr)
        << "</div>\n";
    }
  }
  h << "<h3>Noise model</h3>\n<table><tr><th>sensor</th><th>colour</th><th>white std</th><th>AR std</th>"
       "<th>pole</th><th>poles</th><th>passed on from the road</th><th>floor</th><th>prewhitening order</th></tr>\n";
  for (const auto& n : r.noise)
    h << fmt::format("<tr><td class=\"l\">{}</td><td class=\"l\">{}</td><td>{:.3g}</td><td>{:.3g}</td><td>{:.3f}</td>"
                     "<td>{}</td><td>{:.3g}</td><td>{:.3g}</td><td>{}</td></tr>\n",
                     html_escape(n.channel), n.sensor.coloured ? "coloured" : "white", n.sensor.white, n.sensor.ar,
                     n.sensor.rho, n.sensor.coloured ? n.sensor.order : 0, n.passed_on, n.floor, n.ar_order);
  h << "</table>\n";
  return h.str();
}

}  // namespace

namespace {

// The time histories, residuals and the residual against its explaining variable.
std::vector<std::string> report_plots(const Result& r) {
  namespace rp = qcar::report;
  const std::size_t n = r.t.size();
  const double t_split = r.segment.heldout_begin_s;
  std::vector<std::string> plots;
  const bool has_ext = !r.extended_effects.empty();

  for (std::size_t c = 0; c < r.channels.size(); ++c) {
    const Channel ch = r.channels[c];
    const auto& base = r.baseline_trace.at(ch);
    const auto& ext = r.extended_trace.at(ch);
    std::vector<double> rb(n), re(n);
    for (std::size_t i = 0; i < n; ++i) {
      rb[i] = r.measured[c][i] - base[i];
      re[i] = r.measured[c][i] - ext[i];
    }
    const std::string name = to_string(ch), unit = unit_of(ch);
    const rp::Marker split{t_split, "held-out", "held-out", "#666666", true};
    rp::Plot p(fmt::format("diag-{}-history", name), fmt::format("{}: measured, baseline{}", name, has_ext ? " and extended model" : " model"));
    p.x({"t", "s"}).y({name, unit}).size(1000, 320).marker(split);
    p.line("measured", r.t, r.measured[c], "#888888");
    p.line("baseline", r.t, base, "#d62728");
    if (has_ext) p.line("extended", r.t, ext, "#1f77b4");
    plots.push_back("<h3>" + html_escape(name) + " time history</h3>" + p.svg());
    rp::Plot p2(fmt::format("diag-{}-residual", name), fmt::format("{} residual (measured - model); noise floor {:.3g} {}", name, r.baseline[c].noise_floor, unit));
    p2.x({"t", "s"}).y({"residual", unit}).size(1000, 280).marker(split);
    p2.line("baseline", r.t, rb, "#d62728");
    if (has_ext) p2.line("extended", r.t, re, "#1f77b4");
    plots.push_back("<h3>" + html_escape(name) + " residual</h3>" + p2.svg());
  }

  // Residual against the variable that explains it.
  {
    const std::string top = !r.causes.empty() ? r.causes.front().name : (!r.candidates.empty() ? r.candidates.front().name : "");
    const Trace& tb = r.baseline_trace;
    std::vector<double> x(n), y(n);
    std::string xlabel = "body velocity Xb' [m/s] (baseline model)";
    const std::vector<double>* xv = &tb.vb;
    std::vector<double> derived(n, 0.0);
    if (top == "damper_asymmetry" || top == "actuator_friction") {
      for (std::size_t i = 0; i < n; ++i) derived[i] = tb.vw[i] - tb.vb[i];
      xv = &derived;
      xlabel = "relative velocity Xw' - Xb' [m/s] (baseline model)";
    } else if (top == "spring_nonlinearity") {
      for (std::size_t i = 0; i < n; ++i) derived[i] = r.baseline_trace.at(Channel::Xw)[i] - r.baseline_trace.at(Channel::Xb)[i];
      xv = &derived;
      xlabel = "suspension deflection Xw - Xb [m] (baseline model)";
    } else if ((top == "servovalve_lag" || top == "valve_deadband") && !tb.xs.empty()) {
      xv = &tb.xs;
      xlabel = "spool position xs [m] (baseline model)";
    }
    // The relative displacement residual (the paper's Table II signal), normalised.
    const std::size_t ib = 0, iw = 1;
    for (std::size_t i = 0; i < n; ++i) {
      const double rb = (r.measured[ib][i] - tb.at(Channel::Xb)[i]);
      const double rw = (r.measured[iw][i] - tb.at(Channel::Xw)[i]);
      y[i] = (rw - rb) * 1e3;
    }
    rp::Plot pe("diag-explain", fmt::format("baseline residual of Xw - Xb against the explaining variable (top candidate: {})", top.empty() ? "none" : top));
    pe.x({xlabel, ""}).y({"residual of Xw - Xb", "mm"}).size(800, 420);
    rp::Series sc;
    sc.name = "residual";
    sc.x = *xv;
    sc.y = y;
    sc.kind = rp::Kind::Points;
    sc.color = "#d62728";
    sc.width = 1.2;
    sc.legend = false;
    pe.add(sc);
    plots.push_back("<h3>Residual against the explaining variable</h3>" + pe.svg());
    if (has_ext && std::find(r.extended_effects.begin(), r.extended_effects.end(), "body_friction") != r.extended_effects.end() &&
        !r.extended_trace.ffric.empty()) {
      rp::Plot pf("diag-friction", "fitted body-bearing friction against body velocity (cf. the paper, Fig. 2)");
      pf.x({"body velocity Xb'", "m/s"}).y({"friction force", "N"}).size(800, 420);
      pf.line("fitted friction", r.extended_trace.vb, r.extended_trace.ffric, "#1f77b4");
      plots.push_back("<h3>Fitted friction force (hysteresis)</h3>" + pf.svg());
    }
  }

  return plots;
}

}  // namespace

std::string render_report(const Result& r) {
  const std::vector<std::string> plots = report_plots(r);
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>qcar diagnose: "
    << html_escape(r.input) << "</title>\n<style>body{font-family:sans-serif;margin:2em;max-width:1100px}"
    << "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:3px 8px;text-align:right}"
    << "th{background:#eee}td.l{text-align:left}.verdict{font-size:1.4em;font-weight:bold}"
    << "svg{display:block;margin:0.5em 0}</style></head><body>\n";
  h << "<h1>qcar diagnose</h1>\n<p>Input <code>" << html_escape(r.input) << "</code>, mode "
    << plant::to_string(r.mode) << ", baseline " << html_escape(r.baseline_params.source) << ".</p>\n";
  h << "<p class=\"verdict\" id=\"verdict\">Verdict: " << to_string(r.verdict) << "</p>\n<p>" << html_escape(r.summary)
    << "</p>\n";
  if (!r.remaining.empty()) h << "<p><b>What remains:</b> " << html_escape(r.remaining) << "</p>\n";
  h << fmt::format("<p>Training segment: rows 0-{} (to {:.3f} s); held-out segment: {:.3f}-{:.3f} s ({} rows), never used by a fit.</p>\n",
                   r.segment.train_rows - 1, r.segment.train_end_s, r.segment.heldout_begin_s, r.segment.heldout_end_s,
                   r.segment.rows - r.segment.heldout_begin);

  h << "<h2>Gain on the held-out segment (Table II, done right)</h2>\n<table><tr><th>channel</th><th>noise floor</th>"
       "<th>RMS baseline</th><th>RMS extended</th><th>improvement</th><th>RMS/floor before</th><th>after</th>"
       "<th>Ljung-Box p before</th><th>after</th></tr>\n";
  for (std::size_t c = 0; c < r.baseline.size(); ++c) {
    const auto& b = r.baseline[c];
    const auto& e = r.extended[c];
    h << fmt::format("<tr><td class=\"l\">{}</td><td>{:.4g} {}</td><td>{:.4g}</td><td>{:.4g}</td><td>{:.1f} %</td>"
                     "<td>{:.3g}</td><td>{:.3g}</td><td>{:.3g}</td><td>{:.3g}</td></tr>\n",
                     to_string(b.channel), b.noise_floor, unit_of(b.channel), b.rms_heldout, e.rms_heldout,
                     b.rms_heldout > 0 ? 100 * (b.rms_heldout - e.rms_heldout) / b.rms_heldout : 0.0, b.ratio, e.ratio,
                     b.whiteness.p_value, e.whiteness.p_value);
  }
  h << "</table>\n";

  if (!r.causes.empty()) {
    h << "<h2>Causes</h2>\n<ol>\n";
    for (const auto& c : r.causes)
      h << "<li><b>" << html_escape(c.name) << "</b> (" << html_escape(c.description) << "): " << html_escape(c.evidence)
        << "</li>\n";
    h << "</ol>\n";
  }
  h << "<h2>Ranking of candidate effects (each alone, round 1)</h2>\n<p>Statistic: the drop of the noise-normalised "
       "held-out residual sum of squares (likelihood ratio, compared with chi2 at the significance level, and at least "
       "the minimum relative gain), BIC on the training segment beside it.</p>\n"
       "<table id=\"ranking\"><tr><th>#</th><th>candidate</th><th>held-out gain</th><th>LR</th><th>critical</th>"
       "<th>delta BIC</th><th>significant</th><th class=\"l\">fitted parameters</th><th>fit</th></tr>\n";
  int k = 1;
  for (const auto& c : r.candidates) {
    std::string ps;
    for (const auto& p : c.params) ps += fmt::format("{} = {:.4g} {} (baseline {:.4g}); ", p.name, p.value, p.unit, p.baseline);
    if (c.params.empty()) ps = "switched on";
    h << fmt::format("<tr><td>{}</td><td class=\"l\">{}</td><td>{:.2f} %</td><td>{:.4g}</td><td>{:.3g}</td><td>{:.4g}</td>"
                     "<td>{}</td><td class=\"l\">{}</td><td>{} sims, {:.1f} s</td></tr>\n",
                     k++, html_escape(c.name), c.gain_pct, c.lr, c.critical, c.delta_bic, c.significant ? "yes" : "no",
                     html_escape(ps), c.simulations, c.seconds);
  }
  h << "</table>\n";

  h << "<h2>Where the baseline residual concentrates</h2>\n<table><tr><th>region</th><th>share of samples</th>"
       "<th>power ratio in/out</th><th>share of excess power</th></tr>\n";
  for (const auto& g : r.regions)
    h << fmt::format("<tr><td class=\"l\">{}</td><td>{:.1f} %</td><td>{:.3g}</td><td>{:.1f} %</td></tr>\n",
                     html_escape(g.region), 100 * g.fraction_of_samples, g.power_ratio, 100 * g.share_of_excess);
  h << "</table>\n<p>RMS/floor of the baseline residual in ten equal time windows:</p><table><tr><th>channel</th>";
  for (int w = 0; w < 10; ++w) h << "<th>" << w + 1 << "</th>";
  h << "</tr>\n";
  for (const auto& b : r.baseline) {
    h << "<tr><td class=\"l\">" << to_string(b.channel) << "</td>";
    for (double v : b.window_ratio) h << fmt::format("<td>{:.3g}</td>", v);
    h << "</tr>\n";
  }
  h << "</table>\n";
  h << residual_tests_section(r);
  h << "<h2>Plots</h2>\n";
  for (const auto& p : plots) h << "<div class=\"plot\">" << p << "</div>\n";
  h << "<script>document.addEventListener('DOMContentLoaded',function(){var n=0;"
       "document.querySelectorAll('div.plot svg').forEach(function(s){var b=s.getBoundingClientRect();"
       "if(b.width>100&&b.height>100&&s.querySelectorAll('path,polyline,line').length>10)n++;});"
       "document.body.setAttribute('data-rendered-plots',String(n));});</script>\n";
  h << "</body></html>\n";
  return h.str();
}

}  // namespace qcar::diagnose
