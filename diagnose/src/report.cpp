// HTML report with gnuplot SVG plots (see report.h).
#include "qcar/diagnose/report.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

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

std::filesystem::path temp_dir() {
  std::string tmpl = (std::filesystem::temp_directory_path() / "qcar-report-XXXXXX").string();
  if (mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("render_report(): cannot create a temporary directory");
  return tmpl;
}

struct TempDir {
  std::filesystem::path path = temp_dir();
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
};

// Columns of data -> a whitespace table file, every `stride`-th row.
void write_table(const std::filesystem::path& p, const std::vector<const std::vector<double>*>& cols,
                 std::size_t stride) {
  std::ofstream f(p);
  const std::size_t n = cols.empty() ? 0 : cols[0]->size();
  for (std::size_t i = 0; i < n; i += stride) {
    for (std::size_t c = 0; c < cols.size(); ++c) f << (c ? " " : "") << fmt::format("{:.9g}", (*cols[c])[i]);
    f << '\n';
  }
}

}  // namespace

std::string gnuplot_svg(const std::string& script, int width, int height) {
  TempDir dir;
  const auto svg = dir.path / "plot.svg";
  const auto gp = dir.path / "plot.gp";
  {
    std::ofstream f(gp);
    f << fmt::format("set terminal svg size {},{} dynamic enhanced font 'sans,11' background rgb 'white'\n", width, height);
    f << fmt::format("set output '{}'\n", svg.string());
    f << script << "\nunset output\n";
  }
  const std::string cmd = fmt::format("gnuplot '{}' 2>&1", gp.string());
  FILE* pipe = popen(cmd.c_str(), "r");
  if (pipe == nullptr) throw std::runtime_error("render_report(): cannot run gnuplot");
  std::string msg;
  char buf[512];
  while (fgets(buf, sizeof buf, pipe) != nullptr) msg += buf;
  const int rc = pclose(pipe);
  if (rc != 0 || !std::filesystem::exists(svg))
    throw std::runtime_error(fmt::format("render_report(): gnuplot failed (is Debian's gnuplot-nox installed?): {}", msg));
  std::ifstream in(svg);
  std::stringstream ss;
  ss << in.rdbuf();
  std::string s = ss.str();
  const auto pos = s.find("<svg");
  return pos == std::string::npos ? s : s.substr(pos);
}

std::string render_report(const Result& r) {
  TempDir dir;
  const std::size_t n = r.t.size();
  const std::size_t stride = std::max<std::size_t>(1, n / 3000);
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
    const auto file = dir.path / fmt::format("ch{}.dat", c);
    write_table(file, {&r.t, &r.measured[c], &base, &ext, &rb, &re}, stride);
    const std::string name = to_string(ch), unit = unit_of(ch);
    std::string s = fmt::format(
        "set title '{0}: measured, baseline{1}'\nset xlabel 't [s]'\nset ylabel '{0} [{2}]'\nset grid\n"
        "set key outside right\nset arrow from {3},graph 0 to {3},graph 1 nohead dt 2 lc rgb 'gray40'\n"
        "set label 'held-out' at {3},graph 0.95 offset 0.5,0\n"
        "plot '{4}' u 1:2 w l lw 1 lc rgb '#888888' t 'measured', '' u 1:3 w l lw 1.5 lc rgb '#d62728' t 'baseline'",
        name, has_ext ? " and extended model" : " model", unit, t_split, file.string());
    if (has_ext) s += ", '' u 1:4 w l lw 1.5 lc rgb '#1f77b4' t 'extended'";
    plots.push_back("<h3>" + html_escape(name) + " time history</h3>" + gnuplot_svg(s, 1000, 320));
    std::string s2 = fmt::format(
        "set title '{0} residual (measured - model); noise floor {1:.3g} {2}'\nset xlabel 't [s]'\nset ylabel 'residual [{2}]'\n"
        "set grid\nset key outside right\nset arrow from {3},graph 0 to {3},graph 1 nohead dt 2 lc rgb 'gray40'\n"
        "plot '{4}' u 1:5 w l lw 1 lc rgb '#d62728' t 'baseline'",
        name, r.baseline[c].noise_floor, unit, t_split, file.string());
    if (has_ext) s2 += ", '' u 1:6 w l lw 1 lc rgb '#1f77b4' t 'extended'";
    plots.push_back("<h3>" + html_escape(name) + " residual</h3>" + gnuplot_svg(s2, 1000, 280));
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
    const auto file = dir.path / "explain.dat";
    write_table(file, {xv, &y}, stride);
    const std::string s = fmt::format(
        "set title 'baseline residual of Xw - Xb against the explaining variable (top candidate: {})'\n"
        "set xlabel \"{}\"\nset ylabel 'residual of Xw - Xb [mm]'\nset grid\n"
        "plot '{}' u 1:2 w p pt 7 ps 0.25 lc rgb '#d62728' notitle",
        top.empty() ? "none" : top, xlabel, file.string());
    plots.push_back("<h3>Residual against the explaining variable</h3>" + gnuplot_svg(s, 800, 420));
    if (has_ext && std::find(r.extended_effects.begin(), r.extended_effects.end(), "body_friction") != r.extended_effects.end() &&
        !r.extended_trace.ffric.empty()) {
      const auto f2 = dir.path / "friction.dat";
      write_table(f2, {&r.extended_trace.vb, &r.extended_trace.ffric}, std::max<std::size_t>(1, n / 6000));
      const std::string s3 = fmt::format(
          "set title 'fitted body-bearing friction against body velocity (cf. the paper, Fig. 2)'\n"
          "set xlabel \"body velocity Xb' [m/s]\"\nset ylabel 'friction force [N]'\nset grid\n"
          "plot '{}' u 1:2 w l lw 1 lc rgb '#1f77b4' notitle",
          f2.string());
      plots.push_back("<h3>Fitted friction force (hysteresis)</h3>" + gnuplot_svg(s3, 800, 420));
    }
  }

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
  h << "</table>\n<h2>Plots</h2>\n";
  for (const auto& p : plots) h << "<div class=\"plot\">" << p << "</div>\n";
  h << "<script>document.addEventListener('DOMContentLoaded',function(){var n=0;"
       "document.querySelectorAll('div.plot svg').forEach(function(s){var b=s.getBoundingClientRect();"
       "if(b.width>100&&b.height>100&&s.querySelectorAll('path,polyline,line').length>10)n++;});"
       "document.body.setAttribute('data-rendered-plots',String(n));});</script>\n";
  h << "</body></html>\n";
  return h.str();
}

}  // namespace qcar::diagnose
