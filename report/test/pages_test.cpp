// The pages end to end: `qcar paper --report`, `qcar run --out
// DIR` (a real lockstep run over DDS with two controllers, the owner killed
// mid-run) and `qcar record report` of that run's recording, each rendered
// by headless Chromium; the tests read back the figures, their series and
// point counts, and the takeover markers, and check them against what the
// processes wrote (signals.csv), not against the page's own numbers.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "dom.h"
#include "qcar/idl/dds.h"
#include "qcar/idl/launch.h"
#include "qcar/recorder/measured_csv.h"

namespace qcar::report {
namespace {

namespace fs = std::filesystem;
namespace qi = qcar::idl;
using namespace std::chrono_literals;
using test::slurp;
using test::svg_by_id;

std::string bin(const std::string& name) { return qi::find_binary(name, QCAR_BIN_DIR); }

fs::path scratch() {
  static const fs::path p = [] {
    auto d = fs::temp_directory_path() / ("qcar_pages_test_" + std::to_string(getpid()));
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
  }();
  return p;
}

/// Removes the scratch directory after a run without failures (kept to look at otherwise).
struct ScratchCleanup : ::testing::Environment {
  void TearDown() override {
    if (!::testing::UnitTest::GetInstance()->Failed()) fs::remove_all(scratch());
  }
};
const auto* const kCleanup = ::testing::AddGlobalTestEnvironment(new ScratchCleanup);

/// Every named series of a figure is there, laid out by the browser, with at least `min_points` points.
void expect_series(const std::string& dom, const std::string& fig, const std::vector<std::string>& names,
                   long min_points) {
  SCOPED_TRACE(fig);
  const auto s = svg_by_id(dom, fig);
  ASSERT_TRUE(s.found) << "no figure " << fig;
  for (const auto& n : names) {
    ASSERT_EQ(s.series.count(n), 1u) << "figure " << fig << " has no series '" << n << "'";
    EXPECT_TRUE(s.series.at(n).drawn) << n;
    EXPECT_GE(s.series.at(n).points, min_points) << n;
  }
}

bool has_hline(const std::string& dom, const std::string& fig, const std::string& label) {
  for (const auto& h : svg_by_id(dom, fig).hlines)
    if (h.at("data-hline") == label) return true;
  return false;
}

TEST(PaperPage, EveryFigureWithItsSeriesAndThePaperNumbers) {
  const auto page = scratch() / "paper.html";
  qi::Process p(bin("qcar"), {"paper", "--report", page.string()}, (scratch() / "paper.log").string());
  const auto code = p.wait(240s);
  ASSERT_TRUE(code) << "qcar paper did not end within 240 s";
  ASSERT_EQ(*code, 0) << slurp((scratch() / "paper.log").string());
  const std::string dom = test::chromium_dom(page.string());
  // Everything `qcar paper` prints is on the page (its log is stdout + stderr; the text lines are stdout's).
  const std::string text = slurp((scratch() / "paper.log").string());
  std::istringstream lines(text);
  int checked = 0;
  for (std::string l; std::getline(lines, l);) {
    if (l.empty()) continue;
    std::string esc;
    for (char c : l) esc += c == '&' ? "&amp;" : c == '<' ? "&lt;" : c == '>' ? "&gt;" : std::string(1, c);
    EXPECT_NE(dom.find(esc), std::string::npos) << "printed line missing from the page: " << l;
    ++checked;
  }
  EXPECT_GT(checked, 40);
  for (const char* t : {"table-appendix", "table-3", "table-4", "table-section9"})
    EXPECT_NE(dom.find(std::string("id=\"") + t + "\""), std::string::npos) << t;

  const long step_points = 500;  // 15 s at 1 kHz, thinned to the frame's pixel columns
  expect_series(dom, "fig-friction-velocity",
                {"general friction, eq. 9 (PS, step input)", "simple friction, eq. 10 (PS, step input)"}, step_points);
  expect_series(dom, "fig-friction-time", {"general friction, eq. 9", "simple friction, eq. 10"}, step_points);
  expect_series(dom, "fig-step-road", {"Xrd demand (before the filter)", "Xr road (PI road actuator)"}, step_points);
  for (const char* f : {"fig-step-ab", "fig-step-vb", "fig-step-susp", "fig-step-tyre"})
    expect_series(dom, f, {"PS passive", "AS PA active"}, step_points);
  expect_series(dom, "fig-step-xb", {"PS body Xb", "AS body Xb", "PS wheel Xw", "AS wheel Xw"}, step_points);
  expect_series(dom, "fig-step-ua", {"AS PA active"}, step_points);
  expect_series(dom, "fig-step-fhyd", {"AS PA active"}, step_points);
  // The paper's printed numbers as reference lines (Table III, Table IV).
  EXPECT_TRUE(has_hline(dom, "fig-step-ab", "paper PS -2.14"));
  EXPECT_TRUE(has_hline(dom, "fig-step-ab", "paper AS -1.35"));
  EXPECT_TRUE(has_hline(dom, "fig-step-susp", "paper AS -4.42"));
  EXPECT_TRUE(has_hline(dom, "fig-step-ua", "paper 4.65 V"));
  EXPECT_TRUE(has_hline(dom, "fig-step-fhyd", "paper -561 N"));
  // ISO 8608: the generated profile at the three speeds against eq. 2 for every class.
  expect_series(dom, "fig-iso-psd",
                {"generated class E at 50 km/h (Welch)", "generated class E at 100 km/h (Welch)",
                 "generated class E at 150 km/h (Welch)"},
                40);  // 1/20-decade bands over about three decades
  for (char c = 'A'; c <= 'E'; ++c) {
    const auto s = svg_by_id(dom, "fig-iso-psd");
    bool found = false;
    for (const auto& [name, info] : s.series)
      if (name.rfind(std::string("class ") + c + " (eq. 2", 0) == 0) found = info.drawn && info.points > 100;
    EXPECT_TRUE(found) << "class " << c << " band";
  }
  expect_series(dom, "fig-iso-time", {"PS passive, 100 km/h", "AS PA active, 100 km/h"}, 500);
  for (const char* f : {"fig-iso-speed-ab", "fig-iso-speed-susp"})
    expect_series(dom, f,
                  {"PS passive on the nominal plant", "AS PA active on the nominal plant",
                   "PS passive on the paper-design plant", "AS PA active on the paper-design plant"},
                  3);
  expect_series(dom, "fig-transmissibility",
                {"PS passive, nominal plant", "PS passive, paper-design plant", "AS PA, gains on the nominal plant",
                 "AS PA, gains on the paper-design plant (their design model)"},
                500);
  // Each caption names the paper figure it stands for, and the parameter set.
  for (const auto& [id, fig] : std::vector<std::pair<std::string, std::string>>{
           {"fig-friction-velocity", "Fig. 2 "}, {"fig-step-ab", "Fig. 10."}, {"fig-step-road", "Fig. 11 "},
           {"fig-step-xb", "Fig. 14 "}, {"fig-step-ua", "Fig. 15 "}, {"fig-step-vb", "Fig. 16 "},
           {"fig-step-susp", "Figs. 13 and 17"}, {"fig-iso-time", "Fig. 18 "}}) {
    const auto a = dom.find("id=\"figure-" + id + "\"");
    ASSERT_NE(a, std::string::npos) << id;
    const auto cap = dom.substr(dom.find("<figcaption>", a), dom.find("</figure>", a) - dom.find("<figcaption>", a));
    EXPECT_NE(cap.find("Stands for"), std::string::npos) << id;
    EXPECT_NE(cap.find(fig), std::string::npos) << id << ": " << cap;
    EXPECT_NE(cap.find("Parameter set: built-in reference set"), std::string::npos) << id << ": " << cap;
  }
}

/// One lockstep run with two controllers, the owner (strength 20) SIGKILLed
/// mid-run, recorded; shared by the run-page and record-report tests.
struct FailoverRun {
  fs::path dir = scratch() / "run";
  recorder::MeasuredData signals;
  double takeover_t = -1;  ///< first period controller 2 drove (from signals.csv)
  std::string error;
  FailoverRun() {
    fs::create_directories(dir);
    // Lockstep is not paced (about 5000 periods/s here): 30 s of run time outlast the kill at 1.5 s wall.
    // Over UDP: a SIGKILLed participant's shared-memory port can cut a live
    // peer's data path in Fast DDS 2.9 (docs/dds.md, "SIGKILL and shared memory").
    std::ofstream(dir / "failover.toml") << "[run]\nname = \"failover\"\nmode = \"active\"\ntiming = \"lockstep\"\ntransport = \"udp\"\n"
                                            "duration = 30.0\n[road]\nprofile = \"step\"\n"
                                            "[record]\nfile = \"run.mcap\"\n"
                                            "[[controller]]\nlaw = \"pa\"\nstrength = 20\nkill = 1.5\n"
                                            "[[controller]]\nlaw = \"pa\"\nstrength = 10\n";
    qi::Process run(bin("qcar"),
                    {"run", (dir / "failover.toml").string(), "--out", (dir / "out").string(), "--domain",
                     std::to_string(qi::private_domain(141)), "--profiles", QCAR_PROFILES_FILE},
                    (dir / "run.log").string());
    const auto code = run.wait(150s);
    if (!code || *code != 0) {
      error = "qcar run failed: " + slurp((dir / "run.log").string());
      return;
    }
    signals = recorder::read_measured_csv((dir / "out/signals.csv").string());
    const auto& ctl = signals.col("controller");
    for (std::size_t k = 1; k < ctl.size(); ++k)
      if (ctl[k] == 2 && ctl[k - 1] == 1) {
        takeover_t = signals.col("t")[k];
        break;
      }
  }
};

const FailoverRun& failover() {
  static const FailoverRun r;
  return r;
}

void expect_takeover_marked(const std::string& dom, double takeover_t, double h) {
  const auto c = svg_by_id(dom, "run-controller");
  ASSERT_TRUE(c.found);
  ASSERT_EQ(c.series.size(), 1u);
  EXPECT_TRUE(c.series.begin()->second.drawn);
  EXPECT_GE(c.series.begin()->second.points, 3);  // 1, then 2 (step vertices)
  bool swap = false;
  for (const auto& m : c.markers)
    if (m.at("data-marker") == "swap") swap |= std::abs(std::stod(m.at("data-x")) - takeover_t) < 0.5 * h;
  EXPECT_TRUE(swap) << "no swap marker at the takeover t = " << takeover_t;
}

TEST(RunPage, LockstepFailoverMarksTheTakeoverAndTheKill) {
  const auto& r = failover();
  ASSERT_TRUE(r.error.empty()) << r.error;
  ASSERT_GT(r.takeover_t, 0) << "controller 2 never took over from controller 1 (signals.csv)";
  const auto page = r.dir / "out/report.html";
  ASSERT_TRUE(fs::exists(page));
  const std::string dom = test::chromium_dom(page.string());
  const double h = 1e-3;
  expect_takeover_marked(dom, r.takeover_t, h);
  const auto c = svg_by_id(dom, "run-controller");
  std::vector<double> kills;
  for (const auto& m : c.markers)
    if (m.at("data-marker") == "kill") kills.push_back(std::stod(m.at("data-x")));
  ASSERT_EQ(kills.size(), 1u) << "the scenario's kill of controller-1 is not marked";
  // The kill is marked at the period whose measurement went out after it: before the takeover.
  EXPECT_LE(kills[0], r.takeover_t + h);
  const long n = static_cast<long>(r.signals.rows());
  for (const char* f : {"run-ab", "run-ua", "run-fhyd"}) expect_series(dom, f, {}, 0);
  expect_series(dom, "run-x", {"xr road", "xb body", "xw wheel"}, 500);
  // A round trip per period (every period had its command: lockstep waits for it).
  const auto rt = svg_by_id(dom, "run-roundtrip");
  ASSERT_TRUE(rt.found);
  EXPECT_GE(rt.series.at("round trip (measurement out -> command in)").points, n - 2);
  EXPECT_TRUE(rt.series.at("round trip (measurement out -> command in)").drawn);
  const auto hist = svg_by_id(dom, "run-roundtrip-hist");
  ASSERT_TRUE(hist.found);
  EXPECT_GE(hist.series.at("round trips").points, 3);
  EXPECT_NE(dom.find("id=\"run-deadlines\""), std::string::npos);
}

TEST(RecordReport, RecordingOfTheFailoverMarksTheSameTakeover) {
  const auto& r = failover();
  ASSERT_TRUE(r.error.empty()) << r.error;
  ASSERT_GT(r.takeover_t, 0);
  const auto page = r.dir / "rec.html";
  qi::Process p(bin("qcar"), {"record", "report", (r.dir / "out/run.mcap").string(), "--out", page.string()},
                (r.dir / "rec.log").string());
  const auto code = p.wait(120s);
  ASSERT_TRUE(code && *code == 0) << slurp((r.dir / "rec.log").string());
  const std::string dom = test::chromium_dom(page.string());
  expect_takeover_marked(dom, r.takeover_t, 1e-3);
  const auto rt = svg_by_id(dom, "run-roundtrip");
  ASSERT_TRUE(rt.found);
  EXPECT_GE(rt.series.at("round trip (measurement out -> command in)").points, static_cast<long>(r.signals.rows()) - 2);
  // Bad input: a file that is not a recording fails naming it, writes nothing.
  std::ofstream(r.dir / "not.mcap") << "not an mcap file";
  qi::Process bad(bin("qcar"), {"record", "report", (r.dir / "not.mcap").string(), "--out", (r.dir / "bad.html").string()},
                  (r.dir / "bad.log").string());
  const auto bc = bad.wait(30s);
  ASSERT_TRUE(bc);
  EXPECT_NE(*bc, 0);
  EXPECT_FALSE(fs::exists(r.dir / "bad.html"));
  EXPECT_NE(slurp((r.dir / "bad.log").string()).find("not.mcap"), std::string::npos);
}

}  // namespace
}  // namespace qcar::report
