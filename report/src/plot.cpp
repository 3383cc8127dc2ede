// Inline SVG plots (see plot.h).
#include "qcar/report/plot.h"
#include "qcar/report/plot_svg.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include <fmt/format.h>

namespace qcar::report {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool usable(double v, bool log) { return std::isfinite(v) && (!log || v > 0); }

/// Width estimate of a text in the 12-13 px sans font [px] (legend layout).
double text_width(const std::string& s, double px = 12.5) {
  double w = 0;
  for (unsigned char c : s)
    if ((c & 0xC0) != 0x80) w += (c == ' ' || c == 'i' || c == 'l' || c == '.' || c == ',') ? 0.32 : 0.62;
  return w * px;
}

std::string axis_title(const Axis& a) { return a.unit.empty() ? a.label : a.label + " [" + a.unit + "]"; }

/// A tick label: as few digits as the step needs.
std::string tick_label(double v, double step, bool log) {
  if (log) return fmt::format("{:g}", v);
  if (std::abs(v) < 1e-9 * std::abs(step)) v = 0;
  const double a = std::max(std::abs(v), std::abs(step));
  if (a >= 1e5 || (a < 1e-3 && v != 0)) return fmt::format("{:.3g}", v);
  int dec = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  const double mant = step / std::pow(10.0, std::floor(std::log10(step) + 1e-9));
  if (std::abs(mant - 2.5) < 1e-6 && step < 10) ++dec;
  return fmt::format("{:.{}f}", v, dec);
}

using plot_svg::Scale;

/// Data range of one axis; a fixed min/max wins.
std::pair<double, double> range_of(const Axis& a, std::vector<double> vals, bool margin, bool include_zero) {
  double lo = INFINITY, hi = -INFINITY;
  for (double v : vals)
    if (usable(v, a.log)) {
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  if (include_zero && !a.log) {
    lo = std::min(lo, 0.0);
    hi = std::max(hi, 0.0);
  }
  if (!std::isfinite(lo)) lo = a.log ? 1 : 0, hi = a.log ? 10 : 1;
  if (a.log) {
    if (hi <= lo) lo /= 2, hi *= 2;
    lo = std::pow(10.0, std::floor(std::log10(lo) + 1e-9));
    hi = std::pow(10.0, std::ceil(std::log10(hi) - 1e-9));
    if (hi <= lo) hi = lo * 10;
  } else {
    if (hi <= lo) {
      const double d = lo == 0 ? 1 : std::abs(lo) * 0.1;
      lo -= d, hi += d;
    } else if (margin) {
      const double d = (hi - lo) * 0.05;
      if (!(include_zero && lo == 0)) lo -= d;
      hi += d;
    }
  }
  if (a.min) lo = *a.min;
  if (a.max) hi = *a.max;
  if (!(hi > lo)) throw std::invalid_argument(fmt::format("plot axis '{}': empty range [{}, {}]", a.label, lo, hi));
  return {lo, hi};
}

/// Indices of the samples to draw: all when few; else per pixel column of a
/// monotone x the first, minimum, maximum and last; else every k-th.
std::vector<std::size_t> thin(const Series& s, const Scale& sx, std::size_t max_points) {
  const std::size_t n = s.x.size();
  std::vector<std::size_t> idx;
  if (n <= max_points) {
    idx.resize(n);
    for (std::size_t i = 0; i < n; ++i) idx[i] = i;
    return idx;
  }
  bool monotone = true;
  for (std::size_t i = 1; i < n && monotone; ++i)
    if (std::isfinite(s.x[i]) && std::isfinite(s.x[i - 1]) && s.x[i] < s.x[i - 1]) monotone = false;
  if (!monotone) {
    const std::size_t k = (n + max_points - 1) / max_points;
    for (std::size_t i = 0; i < n; i += k) idx.push_back(i);
    if (idx.back() != n - 1) idx.push_back(n - 1);
    return idx;
  }
  std::size_t i = 0;
  while (i < n) {
    if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) {
      idx.push_back(i++);  // keeps the gap
      continue;
    }
    const long col = std::lround(sx(s.x[i]));
    std::size_t j = i, lo = i, hi = i;
    while (j < n && std::isfinite(s.x[j]) && std::isfinite(s.y[j]) && std::lround(sx(s.x[j])) == col) {
      if (s.y[j] < s.y[lo]) lo = j;
      if (s.y[j] > s.y[hi]) hi = j;
      ++j;
    }
    std::set<std::size_t> keep = {i, lo, hi, j - 1};
    idx.insert(idx.end(), keep.begin(), keep.end());
    i = j;
  }
  return idx;
}

}  // namespace

std::string escape(std::string_view text) {
  std::string o;
  o.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      case '\'': o += "&#39;"; break;
      default: o += c;
    }
  }
  return o;
}

const std::vector<std::string>& palette() {
  // Okabe-Ito, black first for the reference series.
  static const std::vector<std::string> p = {"#0072B2", "#D55E00", "#009E73", "#CC79A7",
                                             "#E69F00", "#56B4E9", "#000000", "#F0E442"};
  return p;
}

std::vector<double> linear_ticks(double lo, double hi, int target) {
  std::vector<double> t;
  if (!(hi > lo) || !std::isfinite(lo) || !std::isfinite(hi)) return t;
  const double raw = (hi - lo) / std::max(1, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  for (double v = std::ceil(lo / step - 1e-9) * step; v <= hi + step * 1e-9; v += step)
    t.push_back(std::abs(v) < step * 1e-9 ? 0.0 : v);
  return t;
}

std::vector<double> log_ticks(double lo, double hi) {
  std::vector<double> t;
  if (!(hi > lo) || lo <= 0) return t;
  const int d0 = static_cast<int>(std::floor(std::log10(lo) + 1e-9));
  const int d1 = static_cast<int>(std::ceil(std::log10(hi) - 1e-9));
  const bool fine = d1 - d0 <= 3;
  for (int d = d0; d <= d1; ++d)
    for (double m : fine ? std::vector<double>{1, 2, 5} : std::vector<double>{1}) {
      const double v = m * std::pow(10.0, d);
      if (v >= lo * (1 - 1e-9) && v <= hi * (1 + 1e-9)) t.push_back(v);
    }
  return t;
}

Series histogram(std::string name, const std::vector<double>& values, int bins, std::optional<double> lo,
                 std::optional<double> hi, std::string color) {
  if (bins < 1) throw std::invalid_argument("histogram '" + name + "': bins must be >= 1");
  double a = INFINITY, b = -INFINITY;
  for (double v : values)
    if (std::isfinite(v)) a = std::min(a, v), b = std::max(b, v);
  if (lo) a = *lo;
  if (hi) b = *hi;
  if (!std::isfinite(a)) a = 0, b = 1;
  if (!(b > a)) b = a + (a == 0 ? 1 : std::abs(a) * 0.1);
  Series s;
  s.name = std::move(name);
  s.kind = Kind::Bars;
  s.color = std::move(color);
  s.bar_width = (b - a) / bins;
  s.x.resize(bins);
  s.y.assign(bins, 0.0);
  for (int i = 0; i < bins; ++i) s.x[i] = a + i * s.bar_width;
  for (double v : values) {
    if (!std::isfinite(v) || v < a || v > b) continue;
    const int i = std::min(bins - 1, static_cast<int>((v - a) / s.bar_width));
    s.y[i] += 1;
  }
  return s;
}

Plot::Plot(std::string id, std::string title) : id_(std::move(id)), title_(std::move(title)) {}
Plot& Plot::x(Axis a) { x_ = std::move(a); return *this; }
Plot& Plot::y(Axis a) { y_ = std::move(a); return *this; }
Plot& Plot::size(int w, int h) { width_ = w; height_ = h; return *this; }
Plot& Plot::add(Series s) { series_.push_back(std::move(s)); return *this; }
Plot& Plot::line(std::string name, std::vector<double> x, std::vector<double> y, std::string color, bool dashed) {
  Series s;
  s.name = std::move(name);
  s.x = std::move(x);
  s.y = std::move(y);
  s.color = std::move(color);
  s.dashed = dashed;
  return add(std::move(s));
}
Plot& Plot::span(Span s) { spans_.push_back(std::move(s)); return *this; }
Plot& Plot::marker(Marker m) { markers_.push_back(std::move(m)); return *this; }
Plot& Plot::hline(HLine h) { hlines_.push_back(std::move(h)); return *this; }

namespace plot_svg {

void check(const std::string& id, const std::string& title, const std::vector<Series>& series) {
  if (id.empty()) throw std::invalid_argument("plot '" + title + "': empty id");
  for (const auto& s : series)
    if (s.x.size() != s.y.size())
      throw std::invalid_argument(fmt::format("plot '{}': series '{}' has {} x and {} y values", id, s.name,
                                              s.x.size(), s.y.size()));
}

std::vector<std::string> series_colors(const std::vector<Series>& series) {
  std::vector<std::string> colors;
  std::size_t next = 0;
  for (const auto& s : series) colors.push_back(s.color.empty() ? palette()[next++ % palette().size()] : s.color);
  return colors;
}

std::vector<LegendEntry> legend_entries(const std::vector<Series>& series, const std::vector<std::string>& colors,
                                        const std::vector<Span>& spans) {
  std::vector<LegendEntry> legend;
  for (std::size_t i = 0; i < series.size(); ++i)
    if (series[i].legend) legend.push_back({series[i].name, colors[i], series[i].kind, series[i].dashed, false});
  std::set<std::string> span_kinds;
  for (const auto& s : spans)
    if (!s.label.empty() && span_kinds.insert(s.kind).second) legend.push_back({s.label, s.color, Kind::Bars, false, true});
  return legend;
}

Frame layout(int width, int height, const std::vector<LegendEntry>& legend) {
  Frame f;
  f.plot_w = width - f.left - f.right;
  // Legend rows (wrapped to the frame's width).
  auto& rows = f.legend_rows;
  rows.resize(1);
  double xcur = 0;
  for (std::size_t i = 0; i < legend.size(); ++i) {
    const double w = 30 + text_width(legend[i].text) + 18;
    if (xcur > 0 && xcur + w > f.plot_w) rows.emplace_back(), xcur = 0;
    rows.back().push_back({i, xcur});
    xcur += w;
  }
  f.legend_h = legend.empty() ? 0 : 18.0 * rows.size() + 6;
  f.top = f.title_h + f.legend_h + 8;
  f.total_h = height + f.legend_h;
  f.plot_h = f.total_h - f.top - f.bottom;
  return f;
}

void fit_scales(Frame& f, const Axis& x, const Axis& y, const std::vector<Series>& series,
                const std::vector<Span>& spans, const std::vector<Marker>& markers, const std::vector<HLine>& hlines) {
  std::vector<double> xs, ys;
  bool bars = false;
  for (const auto& s : series) {
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.y[i]) || (y.log && s.y[i] <= 0) || !usable(s.x[i], x.log)) continue;
      xs.push_back(s.x[i]);
      ys.push_back(s.y[i]);
      if (s.kind == Kind::Bars) xs.push_back(s.x[i] + s.bar_width);
    }
    bars |= s.kind == Kind::Bars;
  }
  for (const auto& s : spans) xs.push_back(s.x0), xs.push_back(s.x1);
  for (const auto& m : markers) xs.push_back(m.x);
  for (const auto& h : hlines) ys.push_back(h.y);
  std::tie(f.x0, f.x1) = range_of(x, xs, bars, false);
  std::tie(f.y0, f.y1) = range_of(y, ys, true, bars);
  f.sx = Scale{f.x0, f.x1, f.left, f.left + f.plot_w, x.log};
  f.sy = Scale{f.y0, f.y1, f.top + f.plot_h, f.top, y.log};
}

void write_frame(std::ostream& o, const std::string& id, const std::string& title, int width, const Frame& f) {
  const double left = f.left, top = f.top, plot_w = f.plot_w, plot_h = f.plot_h, total_h = f.total_h;
  o << fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"qcar-plot\" id=\"{}\" data-title=\"{}\" width=\"{}\" "
      "height=\"{:.0f}\" viewBox=\"0 0 {} {:.0f}\" font-family=\"DejaVu Sans, Arial, sans-serif\" font-size=\"12\" "
      "role=\"img\" aria-label=\"{}\">\n",
      escape(id), escape(title), width, total_h, width, total_h, escape(title));
  o << fmt::format("<rect width=\"100%\" height=\"100%\" fill=\"#ffffff\"/>\n");
  o << fmt::format("<clipPath id=\"{}-clip\"><rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\"/></clipPath>\n",
                   escape(id), left, top, plot_w, plot_h);
  o << fmt::format("<text class=\"title\" x=\"{:.1f}\" y=\"18\" font-size=\"14.5\" font-weight=\"bold\">{}</text>\n", left,
                   escape(title));
}

void write_legend(std::ostream& o, const std::vector<LegendEntry>& legend, const Frame& f) {
  const auto& rows = f.legend_rows;
  const double left = f.left, title_h = f.title_h;
  for (std::size_t r = 0; r < rows.size(); ++r)
    for (const auto& [i, off] : rows[r]) {
      const auto& e = legend[i];
      const double lx = left + off, ly = title_h + 6 + 18.0 * r + 9;
      o << "<g class=\"legend-item\" data-legend=\"" << escape(e.text) << "\">";
      if (e.span)
        o << fmt::format("<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"24\" height=\"11\" fill=\"{}\" fill-opacity=\"0.45\"/>",
                         lx, ly - 6, e.color);
      else if (e.kind == Kind::Bars)
        o << fmt::format("<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"24\" height=\"11\" fill=\"{}\" fill-opacity=\"0.75\"/>",
                         lx, ly - 6, e.color);
      else if (e.kind == Kind::Points)
        o << fmt::format("<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"3.5\" fill=\"{}\"/>", lx + 12, ly, e.color);
      else
        o << fmt::format("<line x1=\"{:.1f}\" y1=\"{:.1f}\" x2=\"{:.1f}\" y2=\"{:.1f}\" stroke=\"{}\" stroke-width=\"2.5\"{}/>",
                         lx, ly, lx + 24, ly, e.color, e.dashed ? " stroke-dasharray=\"6 3\"" : "");
      o << fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"12.5\">{}</text></g>\n", lx + 30, ly + 4.5,
                       escape(e.text));
    }
}

void write_axes(std::ostream& o, const std::string& id, const Axis& x, const Axis& y, const std::vector<Span>& spans,
                const Frame& f) {
  const double left = f.left, top = f.top, plot_w = f.plot_w, plot_h = f.plot_h, total_h = f.total_h;
  const double x0 = f.x0, x1 = f.x1, y0 = f.y0, y1 = f.y1;
  const Scale& sx = f.sx;
  const Scale& sy = f.sy;
  // Grid and ticks.
  const auto xt = x.log ? log_ticks(x0, x1) : linear_ticks(x0, x1, std::max(4, static_cast<int>(plot_w / 110)));
  const auto yt = y.log ? log_ticks(y0, y1) : linear_ticks(y0, y1, std::max(3, static_cast<int>(plot_h / 55)));
  const double xstep = xt.size() > 1 ? xt[1] - xt[0] : (x1 - x0), ystep = yt.size() > 1 ? yt[1] - yt[0] : (y1 - y0);
  o << "<g class=\"grid\" stroke=\"#e3e3e3\" stroke-width=\"1\">";
  for (double v : xt) o << fmt::format("<line x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{0:.1f}\" y2=\"{2:.1f}\"/>", sx(v), top, top + plot_h);
  for (double v : yt) o << fmt::format("<line x1=\"{1:.1f}\" y1=\"{0:.1f}\" x2=\"{2:.1f}\" y2=\"{0:.1f}\"/>", sy(v), left, left + plot_w);
  o << "</g>\n";
  // Spans under the data.
  o << fmt::format("<g clip-path=\"url(#{}-clip)\">", escape(id));
  for (const auto& s : spans) {
    const double a = sx(std::max(s.x0, x0)), b = sx(std::min(s.x1, x1));
    o << fmt::format("<rect class=\"span\" data-span=\"{}\" data-x0=\"{:.6g}\" data-x1=\"{:.6g}\" x=\"{:.1f}\" y=\"{:.1f}\" "
                     "width=\"{:.1f}\" height=\"{:.1f}\" fill=\"{}\" fill-opacity=\"0.35\"/>",
                     escape(s.kind), s.x0, s.x1, a, top, std::max(1.0, b - a), plot_h, s.color);
  }
  o << "</g>\n";
  o << fmt::format("<g class=\"ticks\"><rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" fill=\"none\" "
                   "stroke=\"#444\" stroke-width=\"1\"/>",
                   left, top, plot_w, plot_h);
  for (double v : xt)
    o << fmt::format("<line x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{0:.1f}\" y2=\"{2:.1f}\" stroke=\"#444\"/>"
                     "<text x=\"{0:.1f}\" y=\"{3:.1f}\" text-anchor=\"middle\">{4}</text>",
                     sx(v), top + plot_h, top + plot_h + 5, top + plot_h + 18, escape(tick_label(v, xstep, x.log)));
  for (double v : yt)
    o << fmt::format("<line x1=\"{1:.1f}\" y1=\"{0:.1f}\" x2=\"{2:.1f}\" y2=\"{0:.1f}\" stroke=\"#444\"/>"
                     "<text x=\"{3:.1f}\" y=\"{4:.1f}\" text-anchor=\"end\">{5}</text>",
                     sy(v), left - 5, left, left - 8, sy(v) + 4, escape(tick_label(v, ystep, y.log)));
  o << "</g>\n";
  o << fmt::format("<text class=\"xlabel\" x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"middle\" font-size=\"13\">{}</text>\n",
                   left + plot_w / 2, total_h - 10, escape(axis_title(x)));
  o << fmt::format("<text class=\"ylabel\" transform=\"translate(16,{:.1f}) rotate(-90)\" text-anchor=\"middle\" "
                   "font-size=\"13\">{}</text>\n",
                   top + plot_h / 2, escape(axis_title(y)));
}

void write_marker_lines(std::ostream& o, const std::vector<Marker>& markers, const Frame& f) {
  const double top = f.top, plot_h = f.plot_h;
  for (const auto& m : markers) {
    if (m.x < f.x0 || m.x > f.x1) continue;
    o << fmt::format("<line class=\"marker\" data-marker=\"{0}\" data-x=\"{1:.6g}\" x1=\"{2:.1f}\" y1=\"{3:.1f}\" "
                     "x2=\"{2:.1f}\" y2=\"{4:.1f}\" stroke=\"{5}\" stroke-width=\"1.6\"{6}/>\n",
                     escape(m.kind), m.x, f.sx(m.x), top, top + plot_h, m.color, m.dashed ? " stroke-dasharray=\"5 3\"" : "");
  }
}

void write_series(std::ostream& o, const std::string& id, const Axis& x, const Axis& y,
                  const std::vector<Series>& series, const std::vector<std::string>& colors, const Frame& f) {
  const double top = f.top, plot_w = f.plot_w, plot_h = f.plot_h, y0 = f.y0;
  const Scale& sx = f.sx;
  const Scale& sy = f.sy;
  o << fmt::format("<g clip-path=\"url(#{}-clip)\">\n", escape(id));
  const std::size_t max_points = static_cast<std::size_t>(std::max(400.0, 2 * plot_w));
  for (std::size_t si = 0; si < series.size(); ++si) {
    const Series& s = series[si];
    const std::string& c = colors[si];
    std::ostringstream g;
    std::size_t drawn = 0;
    const auto ok = [&](std::size_t i) { return usable(s.x[i], x.log) && usable(s.y[i], y.log); };
    if (s.kind == Kind::Bars) {
      for (std::size_t i = 0; i < s.x.size(); ++i) {
        if (!std::isfinite(s.y[i]) || s.y[i] <= 0 || (y.log && s.y[i] <= 0)) continue;
        const double a = sx(s.x[i]), b = sx(s.x[i] + s.bar_width);
        const double base = y.log ? top + plot_h : sy(std::max(0.0, y0));
        g << fmt::format("<rect x=\"{:.2f}\" y=\"{:.2f}\" width=\"{:.2f}\" height=\"{:.2f}\" fill=\"{}\" "
                         "fill-opacity=\"0.75\" stroke=\"{}\" stroke-width=\"0.6\"/>",
                         a, sy(s.y[i]), std::max(0.5, b - a), std::max(0.0, base - sy(s.y[i])), c, c);
        ++drawn;
      }
    } else if (s.kind == Kind::Points) {
      const auto idx = thin(s, sx, 50000);  // a scatter shows its density: thinned only when huge
      std::string d;
      for (std::size_t i : idx)
        if (ok(i)) {
          d += fmt::format("M{:.1f},{:.1f}h0.01", sx(s.x[i]), sy(s.y[i]));
          ++drawn;
        }
      if (!d.empty())
        g << fmt::format("<path d=\"{}\" stroke=\"{}\" stroke-width=\"{:.1f}\" stroke-linecap=\"round\" fill=\"none\"/>", d,
                         c, 2 * s.width);
    } else {
      std::vector<std::size_t> idx;
      if (s.kind == Kind::Step) {  // vertices where the value changes
        for (std::size_t i = 0; i < s.x.size(); ++i)
          if (i == 0 || i + 1 == s.x.size() || s.y[i] != s.y[i - 1] || !ok(i) || !ok(i - 1)) idx.push_back(i);
      } else {
        idx = thin(s, sx, max_points);
      }
      std::string pts;
      double prev_y = kNaN;
      auto flush = [&] {
        if (!pts.empty())
          g << fmt::format("<polyline points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"{:.1f}\" "
                           "stroke-linejoin=\"round\"{}/>",
                           pts, c, s.width, s.dashed ? " stroke-dasharray=\"7 4\"" : "");
        pts.clear();
      };
      for (std::size_t i : idx) {
        if (!ok(i)) {
          flush();
          prev_y = kNaN;
          continue;
        }
        if (s.kind == Kind::Step && std::isfinite(prev_y)) pts += fmt::format("{:.1f},{:.1f} ", sx(s.x[i]), sy(prev_y));
        pts += fmt::format("{:.1f},{:.1f} ", sx(s.x[i]), sy(s.y[i]));
        prev_y = s.y[i];
        ++drawn;
      }
      flush();
    }
    static const char* kinds[] = {"line", "step", "points", "bars"};
    o << fmt::format("<g class=\"series\" data-series=\"{}\" data-kind=\"{}\" data-points=\"{}\" data-samples=\"{}\">",
                     escape(s.name), kinds[static_cast<int>(s.kind)], drawn, s.x.size())
      << g.str() << "</g>\n";
  }
  o << "</g>\n";
}

void write_hlines(std::ostream& o, const Axis& y, const std::vector<HLine>& hlines, const Frame& f) {
  const double left = f.left, plot_w = f.plot_w;
  const Scale& sy = f.sy;
  std::vector<std::pair<double, double>> placed;  // (right end, baseline) of the labels drawn
  for (const auto& h : hlines) {
    if (!usable(h.y, y.log) || h.y < f.y0 || h.y > f.y1) continue;
    // Labels of close lines side by side, not on top of each other.
    double lx = left + plot_w - 4;
    const double ly = sy(h.y) - 4, w = text_width(h.label, 11.5) + 14;
    for (bool moved = true; moved;) {
      moved = false;
      for (const auto& [px, py] : placed)
        if (std::abs(py - ly) < 13 && lx > px - w && lx - w < px) {
          lx = px - w;
          moved = true;
        }
    }
    placed.push_back({lx, ly});
    o << fmt::format("<g class=\"hline-item\"><line class=\"hline\" data-hline=\"{0}\" data-y=\"{1:.6g}\" x1=\"{2:.1f}\" "
                     "y1=\"{3:.1f}\" x2=\"{4:.1f}\" y2=\"{3:.1f}\" stroke=\"{5}\" stroke-width=\"1.2\" "
                     "stroke-dasharray=\"3 3\"/><text x=\"{6:.1f}\" y=\"{7:.1f}\" text-anchor=\"end\" font-size=\"11.5\" "
                     "fill=\"{5}\" stroke=\"#fff\" stroke-width=\"3\" paint-order=\"stroke\">{0}</text></g>\n",
                     escape(h.label), h.y, left, sy(h.y), left + plot_w, h.color, lx, ly);
  }
}

void write_marker_labels(std::ostream& o, const std::vector<Marker>& markers, const Frame& f) {
  const double left = f.left, top = f.top, plot_w = f.plot_w;
  const Scale& sx = f.sx;
  std::vector<std::vector<std::pair<double, double>>> label_rows;  // per row: [x0, x1] taken
  for (const auto& m : markers) {
    if (m.x < f.x0 || m.x > f.x1 || m.label.empty()) continue;
    const double px = sx(m.x), w = text_width(m.label, 11.5) + 8;
    const bool flip = px + 4 + w > left + plot_w;
    const double a = flip ? px - 4 - w : px + 4, b = a + w;
    std::size_t row = 0;
    for (;; ++row) {
      if (row == label_rows.size()) label_rows.emplace_back();
      bool free = true;
      for (const auto& [u, v] : label_rows[row]) free &= b < u || a > v;
      if (free || row >= 6) break;
    }
    label_rows[row].push_back({a, b});
    o << fmt::format("<text class=\"marker-label\" x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"{}\" font-size=\"11.5\" "
                     "fill=\"{}\" stroke=\"#fff\" stroke-width=\"3\" paint-order=\"stroke\">{}</text>\n",
                     flip ? px - 4 : px + 4, top + 14 + 13.0 * static_cast<double>(row), flip ? "end" : "start", m.color,
                     escape(m.label));
  }
}

}  // namespace plot_svg

std::string Plot::svg() const {
  using namespace plot_svg;
  check(id_, title_, series_);
  const auto colors = series_colors(series_);
  const auto legend = legend_entries(series_, colors, spans_);
  Frame f = layout(width_, height_, legend);
  fit_scales(f, x_, y_, series_, spans_, markers_, hlines_);
  std::ostringstream o;
  write_frame(o, id_, title_, width_, f);
  write_legend(o, legend, f);
  write_axes(o, id_, x_, y_, spans_, f);
  // Marker lines under the data (the data stays visible), their labels over it.
  write_marker_lines(o, markers_, f);
  write_series(o, id_, x_, y_, series_, colors, f);
  // Reference lines and markers over the data.
  write_hlines(o, y_, hlines_, f);
  write_marker_labels(o, markers_, f);
  o << "</svg>";
  return o.str();
}

}  // namespace qcar::report
