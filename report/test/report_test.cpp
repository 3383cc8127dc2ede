// qcar::report: the SVG plots and the HTML page, unit by unit, and a page
// rendered by headless Chromium (every series laid out with a box).
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "dom.h"
#include "qcar/report/page.h"
#include "qcar/report/plot.h"
#include "qcar/report/plot_svg.h"
#include "qcar/report/run_page.h"

namespace qcar::report {
namespace {

namespace fs = std::filesystem;
using test::svg_by_id;

TEST(Plot, TextIsEscapedAndDrawnAsWritten) {
  Plot p("p1", "top candidate: body_friction <a & b>");
  p.x({"x_1", "m^2"}).line("series_with_underscores", {0, 1}, {0, 1});
  const std::string s = p.svg();
  EXPECT_NE(s.find(">top candidate: body_friction &lt;a &amp; b&gt;</text>"), std::string::npos) << s;
  EXPECT_NE(s.find(">x_1 [m^2]</text>"), std::string::npos);
  EXPECT_NE(s.find(">series_with_underscores</text>"), std::string::npos);
  EXPECT_EQ(s.find("<tspan"), std::string::npos);  // no sub/superscript markup
}

TEST(Plot, SeriesCarryTheirPointCountsAndLogAxesDropNonPositiveValues) {
  Plot p("p2", "log");
  p.x({"f", "Hz", true}).y({"S", "m^2/Hz", true});
  p.line("psd", {0.1, 1, 10, 100, 1000}, {-1, 0, 1, 10, 100});
  const auto info = svg_by_id(p.svg(), "p2");
  ASSERT_TRUE(info.found);
  ASSERT_EQ(info.series.count("psd"), 1u);
  EXPECT_EQ(info.series.at("psd").points, 3);
  EXPECT_EQ(info.series.at("psd").samples, 5);
}

TEST(Plot, LongSeriesAreThinnedButKeepTheirPeak) {
  std::vector<double> t(200000), y(200000);
  for (std::size_t i = 0; i < t.size(); ++i) t[i] = i * 1e-4, y[i] = std::sin(t[i]);
  y[123457] = 50;  // one sample
  Plot p("p3", "thin");
  p.line("signal", t, y);
  const std::string s = p.svg();
  const auto info = svg_by_id(s, "p3");
  const long npts = info.series.at("signal").points;
  EXPECT_LT(npts, 20000);
  EXPECT_GT(npts, 1000);
  // The spike survives: the highest vertex drawn is the spike's pixel (frame top 58 px, height 256 px,
  // y range [-1, 50] with 5 % margins: 50 sits 2.55 / 56.1 of the height below the top).
  const auto a = s.find("<polyline points=\"", s.find("data-series=\"signal\"")) + 18;
  std::istringstream pts(s.substr(a, s.find('"', a) - a));
  double ymin = 1e9;
  for (std::string xy; pts >> xy;) ymin = std::min(ymin, std::stod(xy.substr(xy.find(',') + 1)));
  EXPECT_NEAR(ymin, 58 + 256 * 2.55 / 56.1, 0.6);
}

TEST(Plot, MismatchedSeriesAndEmptyIdAreRefused) {
  Plot p("p4", "bad");
  p.line("a", {0, 1, 2}, {0, 1});
  EXPECT_THROW(p.svg(), std::invalid_argument);
  EXPECT_THROW(Plot("", "no id").svg(), std::invalid_argument);
}

TEST(Ticks, LinearAndLog) {
  const auto t = linear_ticks(0, 1, 5);
  ASSERT_EQ(t.size(), 6u);
  EXPECT_DOUBLE_EQ(t[1], 0.2);
  const auto l = log_ticks(0.1, 100);
  EXPECT_EQ(l.front(), 0.1);
  EXPECT_EQ(l.back(), 100);
  EXPECT_NE(std::find(l.begin(), l.end(), 5.0), l.end());
  const auto wide = log_ticks(1e-9, 1);
  EXPECT_EQ(wide.size(), 10u);  // decades only
}

TEST(Histogram, CountsEveryFiniteValueInRange) {
  const auto h = histogram("h", {0.1, 0.2, 0.2, 0.9, NAN, 5.0}, 4, 0.0, 1.0);
  ASSERT_EQ(h.y.size(), 4u);
  EXPECT_EQ(h.y[0], 3);
  EXPECT_EQ(h.y[3], 1);
  EXPECT_DOUBLE_EQ(h.bar_width, 0.25);
}

TEST(Page, RendersInHeadlessChromiumWithEverySeriesDrawn) {
  Page page("page <test>");
  page.heading("one").paragraph("a_b & c").table({"k", "v"}, {{"body_friction", "1"}}, "t1");
  Plot a("fig-a", "lines");
  a.x({"t", "s"}).y({"v", "m"}).line("first", {0, 1, 2}, {0, 1, 0}).line("second", {0, 1, 2}, {1, 0, 1}, {}, true);
  a.span({0.5, 1.0, "fallback", "fallback"}).marker({1.5, "swap", "swap 1 -> 2"}).hline({0.5, "ref"});
  Plot b("fig-b", "histogram");
  b.add(histogram("bars", {1, 2, 2, 3, 3, 3}, 3));
  page.figure(a, "caption of a").figure(b, "caption of b");
  const auto file = fs::temp_directory_path() / ("qcar_report_test_" + std::to_string(getpid()) + ".html");
  std::ofstream(file) << page.render();
  const std::string dom = test::chromium_dom(file.string());
  fs::remove(file);
  EXPECT_NE(dom.find("data-rendered-plots=\"2\""), std::string::npos);
  const auto ia = svg_by_id(dom, "fig-a");
  ASSERT_TRUE(ia.found);
  EXPECT_TRUE(ia.series.at("first").drawn);
  EXPECT_TRUE(ia.series.at("second").drawn);
  EXPECT_EQ(ia.series.at("first").points, 3);
  ASSERT_EQ(ia.spans.size(), 1u);
  EXPECT_EQ(ia.spans[0].at("data-span"), "fallback");
  ASSERT_EQ(ia.markers.size(), 1u);
  EXPECT_EQ(ia.markers[0].at("data-x"), "1.5");
  const auto ib = svg_by_id(dom, "fig-b");
  EXPECT_EQ(ib.series.at("bars").points, 3);
  EXPECT_TRUE(ib.series.at("bars").drawn);
  EXPECT_NE(dom.find("<td class=\"l\">body_friction</td>"), std::string::npos);
  EXPECT_NE(ia.rendered_size.find("x"), std::string::npos);
}

TEST(RunPage, MarksSwapsFallbacksAndEvents) {
  RunData r;
  r.title = "run";
  r.rate = 100;
  for (int k = 0; k < 300; ++k) {
    r.t.push_back(k * 0.01);
    r.controller.push_back(k < 100 ? 1 : k < 150 ? 0 : 2);
    r.fallback.push_back(k >= 100 && k < 150 ? 1 : 0);
    r.on_time.push_back(k == 100 ? 0 : 1);
    r.round_trip_ms.push_back(k >= 100 && k < 150 ? NAN : 0.5 + 0.001 * k);
    r.ab.v.push_back(std::sin(k * 0.1));
  }
  r.events.push_back({0.95, "kill", "controller-1 SIGKILL"});
  const std::string html = render_run_page(r);
  const auto c = svg_by_id(html, "run-controller");
  ASSERT_TRUE(c.found);
  ASSERT_EQ(c.spans.size(), 1u);
  EXPECT_EQ(c.spans[0].at("data-x0"), "1");
  EXPECT_EQ(c.spans[0].at("data-x1"), "1.5");
  std::map<std::string, std::string> kinds;
  for (const auto& m : c.markers) kinds[m.at("data-marker")] = m.at("data-x");
  EXPECT_EQ(kinds.at("fallback"), "1");
  EXPECT_EQ(kinds.at("swap"), "1.5");
  EXPECT_EQ(kinds.at("kill"), "0.95");
  const auto rt = svg_by_id(html, "run-roundtrip");
  EXPECT_EQ(rt.series.at("round trip (measurement out -> command in)").points, 250);
  EXPECT_EQ(rt.series.at("deadline miss (command late or missing)").points, 1);
  const auto h = svg_by_id(html, "run-roundtrip-hist");
  EXPECT_GT(h.series.at("round trips").points, 10);
  EXPECT_FALSE(svg_by_id(html, "run-fhyd").found);  // no force given, no figure
  RunData bad = r;
  bad.ab.v.pop_back();
  EXPECT_THROW(render_run_page(bad), std::invalid_argument);
}

// The steps of render_run_page, one at a time: who drove each period.
TEST(RunPageSteps, WhoDroveSplitsIntervalsAndMarksSwapFallbackAndTakeover) {
  RunData r;
  r.rate = 10;
  r.t = {0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7};
  r.controller = {1, 1, 2, 2, 2, 2, 1, 1};
  r.fallback = {0, 0, 0, 0, 1, 1, 0, 0};  // the flag wins over the controller column
  r.events = {{0.35, "kill", "kill controller 2"}};
  run_page::check(r);
  const double h = run_page::period(r);
  EXPECT_DOUBLE_EQ(h, 0.1);
  const auto d = run_page::who_drove(r, h);
  ASSERT_EQ(d.intervals.size(), 4u);
  EXPECT_EQ(d.intervals[2].id, 0);
  EXPECT_EQ(d.intervals[2].k0, 4u);
  EXPECT_EQ(d.intervals[2].k1, 5u);
  ASSERT_EQ(d.spans.size(), 1u);
  EXPECT_DOUBLE_EQ(d.spans[0].x0, 0.4);
  EXPECT_NEAR(d.spans[0].x1, 0.6, 1e-12);
  ASSERT_EQ(d.markers.size(), 4u);  // swap 1 -> 2, fallback, takeover by 1, the kill
  EXPECT_EQ(d.markers[0].kind, "swap");
  EXPECT_EQ(d.markers[1].kind, "fallback");
  EXPECT_EQ(d.markers[2].label, "takeover: controller 1 after fallback");
  EXPECT_EQ(d.markers[3].kind, "kill");
  r.on_time = {1, 1, 1, 0, 0, 0, 1, 1};
  const auto c = run_page::count_deadlines(r, d, h);
  EXPECT_EQ(c.late, 3u);
  EXPECT_EQ(c.fb, 2u);
  EXPECT_TRUE(std::isnan(c.med));  // no round trips
  r.on_time.pop_back();
  EXPECT_THROW(run_page::check(r), std::invalid_argument);
}

// The steps of Plot::svg: the legend wraps to the frame's width and the
// frame grows by its rows; fixed axis limits win over the data.
TEST(PlotSvgSteps, LegendWrapsAndFixedLimitsWin) {
  std::vector<Series> series(6);
  for (std::size_t i = 0; i < series.size(); ++i) {
    series[i].name = "a rather long legend entry number " + std::to_string(i);
    series[i].x = {0, 1, 2};
    series[i].y = {1, 2, 3};
  }
  const auto colors = plot_svg::series_colors(series);
  ASSERT_EQ(colors.size(), 6u);
  EXPECT_NE(colors[0], colors[1]);
  const auto legend = plot_svg::legend_entries(series, colors, {});
  ASSERT_EQ(legend.size(), 6u);
  auto f = plot_svg::layout(600, 300, legend);
  ASSERT_GT(f.legend_rows.size(), 1u);
  EXPECT_DOUBLE_EQ(f.legend_h, 18.0 * static_cast<double>(f.legend_rows.size()) + 6);
  EXPECT_DOUBLE_EQ(f.total_h, 300 + f.legend_h);
  EXPECT_DOUBLE_EQ(f.plot_w, 600 - f.left - f.right);
  plot_svg::fit_scales(f, {"x", "", false, -5.0, 5.0}, {"y", ""}, series, {}, {}, {});
  EXPECT_DOUBLE_EQ(f.x0, -5.0);
  EXPECT_DOUBLE_EQ(f.x1, 5.0);
  EXPECT_DOUBLE_EQ(f.sx(-5.0), f.left);
  EXPECT_DOUBLE_EQ(f.sx(5.0), f.left + f.plot_w);
  EXPECT_LE(f.y0, 1.0);
  EXPECT_GE(f.y1, 3.0);
}


}  // namespace
}  // namespace qcar::report
