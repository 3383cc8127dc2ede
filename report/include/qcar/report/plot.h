#pragma once
// qcar::report - the one plotting module of qcar: self-contained inline SVG
// written here (no gnuplot, no script, no font file), and an HTML page
// builder (page.h). No physics, no DDS.
//
// A Plot is a frame with two axes (linear or log10, ticks with their values,
// labels with units), any number of series (lines, steps, points, histogram
// bars), shaded spans and vertical markers over x, horizontal reference
// lines, and a legend above the frame. Every text is escaped and drawn as
// written (`body_friction` stays `body_friction`).
//
// For tests and tools the SVG carries what it shows as attributes:
//   <svg class="qcar-plot" id="ID" data-title="...">
//   <g class="series" data-series="NAME" data-kind="line|step|points|bars"
//      data-points="N drawn" data-samples="N given">
//   <rect class="span" data-span="KIND" data-x0=".." data-x1="..">
//   <line class="marker" data-marker="KIND" data-x="..">
//   <line class="hline" data-hline="LABEL" data-y="..">
// Long series are thinned to the frame's pixel columns, keeping each
// column's first, minimum, maximum and last sample (peaks survive).

#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace qcar::report {

/// & < > " ' -> entities (text and attribute values).
std::string escape(std::string_view text);

struct Axis {
  Axis(std::string l = {}, std::string u = {}, bool lg = false, std::optional<double> lo = {},
       std::optional<double> hi = {})
      : label(std::move(l)), unit(std::move(u)), log(lg), min(lo), max(hi) {}
  std::string label;  ///< e.g. "body acceleration Xb''"
  std::string unit;   ///< e.g. "m/s^2" (drawn as "label [unit]")
  bool log = false;   ///< log10 scale (values <= 0 are left out)
  std::optional<double> min, max;  ///< fixed range; else from the data (with a margin)
};

enum class Kind { Line, Step, Points, Bars };

struct Series {
  std::string name;
  std::vector<double> x, y;  ///< Bars: x = bin left edges, y = counts; `bar_width` the bin width
  Kind kind = Kind::Line;
  std::string color;         ///< CSS colour; empty: the palette's next
  bool dashed = false;
  double width = 1.6;        ///< stroke width [px] (points: radius)
  double bar_width = 0;
  bool legend = true;
};

struct Span {
  Span(double a = 0, double b = 0, std::string k = {}, std::string l = {}, std::string c = "#f4a582")
      : x0(a), x1(b), kind(std::move(k)), label(std::move(l)), color(std::move(c)) {}
  double x0 = 0, x1 = 0;
  std::string kind;          ///< data-span, e.g. "fallback"
  std::string label;         ///< legend text (first span of a kind only)
  std::string color = "#f4a582";
};

struct Marker {
  Marker(double at = 0, std::string k = {}, std::string l = {}, std::string c = "#333333", bool d = true)
      : x(at), kind(std::move(k)), label(std::move(l)), color(std::move(c)), dashed(d) {}
  double x = 0;
  std::string kind;          ///< data-marker, e.g. "swap", "kill"
  std::string label;         ///< drawn beside the line, at the top of the frame
  std::string color = "#333333";
  bool dashed = true;
};

struct HLine {
  HLine(double at = 0, std::string l = {}, std::string c = "#555555") : y(at), label(std::move(l)), color(std::move(c)) {}
  double y = 0;
  std::string label;         ///< drawn at the right end of the line
  std::string color = "#555555";
};

class Plot {
 public:
  Plot(std::string id, std::string title);

  Plot& x(Axis a);
  Plot& y(Axis a);
  Plot& size(int width, int height);
  Plot& add(Series s);
  /// Shorthand for a line series.
  Plot& line(std::string name, std::vector<double> x, std::vector<double> y, std::string color = {},
             bool dashed = false);
  Plot& span(Span s);
  Plot& marker(Marker m);
  Plot& hline(HLine h);

  const std::string& id() const { return id_; }
  const std::string& title() const { return title_; }
  const std::vector<Series>& series() const { return series_; }

  /// The <svg> element (throws std::invalid_argument for a series whose x
  /// and y differ in length, or an empty id).
  std::string svg() const;

 private:
  std::string id_, title_;
  Axis x_, y_;
  int width_ = 960, height_ = 340;
  std::vector<Series> series_;
  std::vector<Span> spans_;
  std::vector<Marker> markers_;
  std::vector<HLine> hlines_;
};

/// A histogram of `values` (non-finite ones left out) in `bins` equal bins
/// over [lo, hi] (default: the data's range) as a Bars series.
Series histogram(std::string name, const std::vector<double>& values, int bins, std::optional<double> lo = {},
                 std::optional<double> hi = {}, std::string color = {});

/// "Nice" tick values of a linear axis over [lo, hi] (about `target` of them).
std::vector<double> linear_ticks(double lo, double hi, int target = 6);

/// Tick values (powers of ten, and 2 and 5 times them when few decades) of a log axis.
std::vector<double> log_ticks(double lo, double hi);

/// The palette (colour-blind safe, distinct in grey print).
const std::vector<std::string>& palette();

}  // namespace qcar::report
