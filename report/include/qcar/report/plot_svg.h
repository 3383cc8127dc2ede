#pragma once
// The steps of Plot::svg (plot.h), in the order it runs them: check the
// series, give each its colour, lay out the legend and the frame, fit the
// scales, then write the svg layer by layer (frame, legend, grid, spans,
// ticks, axis labels, marker lines, series, reference lines, marker labels).

#include <cmath>
#include <cstddef>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include "qcar/report/plot.h"

namespace qcar::report::plot_svg {

/// Data value -> pixel along one axis (linear or log10).
struct Scale {
  double lo = 0, hi = 1;
  double px0 = 0, px1 = 1;  // pixel of lo and of hi
  bool log = false;
  double operator()(double v) const {
    const double a = log ? std::log10(lo) : lo, b = log ? std::log10(hi) : hi;
    const double u = log ? std::log10(v) : v;
    return px0 + (u - a) / (b - a) * (px1 - px0);
  }
};

struct LegendEntry {
  std::string text, color;
  Kind kind;
  bool dashed, span;
};

/// Where everything goes [px], and the data ranges the scales map.
struct Frame {
  double left = 84, right = 24, title_h = 26, bottom = 50;
  double plot_w = 0, legend_h = 0, top = 0, total_h = 0, plot_h = 0;
  /// Legend rows (wrapped to the frame's width): (entry index, x offset).
  std::vector<std::vector<std::pair<std::size_t, double>>> legend_rows;
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  Scale sx, sy;
};

/// Throws std::invalid_argument for an empty id or a series whose x and y differ in length.
void check(const std::string& id, const std::string& title, const std::vector<Series>& series);
/// Colours: given, else the palette in order.
std::vector<std::string> series_colors(const std::vector<Series>& series);
/// Legend entries: series, then one per span kind.
std::vector<LegendEntry> legend_entries(const std::vector<Series>& series, const std::vector<std::string>& colors,
                                        const std::vector<Span>& spans);
/// The frame of a width x height plot (taller by the legend's rows).
Frame layout(int width, int height, const std::vector<LegendEntry>& legend);
/// Fits the ranges and scales of `f` to the data, spans, markers and reference lines.
void fit_scales(Frame& f, const Axis& x, const Axis& y, const std::vector<Series>& series,
                const std::vector<Span>& spans, const std::vector<Marker>& markers, const std::vector<HLine>& hlines);

void write_frame(std::ostream& o, const std::string& id, const std::string& title, int width, const Frame& f);
void write_legend(std::ostream& o, const std::vector<LegendEntry>& legend, const Frame& f);
/// Grid, spans (under the data), ticks and axis titles.
void write_axes(std::ostream& o, const std::string& id, const Axis& x, const Axis& y, const std::vector<Span>& spans,
                const Frame& f);
/// Marker lines under the data (the data stays visible).
void write_marker_lines(std::ostream& o, const std::vector<Marker>& markers, const Frame& f);
void write_series(std::ostream& o, const std::string& id, const Axis& x, const Axis& y,
                  const std::vector<Series>& series, const std::vector<std::string>& colors, const Frame& f);
/// Reference lines over the data, their labels side by side when close.
void write_hlines(std::ostream& o, const Axis& y, const std::vector<HLine>& hlines, const Frame& f);
/// Marker labels over the data: each in the first row from the top where it overlaps no other label.
void write_marker_labels(std::ostream& o, const std::vector<Marker>& markers, const Frame& f);

}  // namespace qcar::report::plot_svg
