// The diagnosis pipeline end to end, quickly: replay against the lead's
// simulate_inputs interpolation, bad input refused with no output, the JSON
// contract's keys, the extended parameter file, and the HTML report rendered
// in headless Chromium (skipped when Chromium is absent).
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <CLI/CLI.hpp>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "qcar/config/load.h"
#include "qcar/diagnose/cli.h"
#include "qcar/diagnose/diagnose.h"
#include "qcar/diagnose/generate.h"
#include "qcar/diagnose/json.h"
#include "qcar/diagnose/pipeline.h"
#include "qcar/diagnose/report.h"
#include "qcar/cli/cli.h"
#include "qcar/sim/open_loop.h"

namespace qcar::diagnose {
namespace {

namespace fs = std::filesystem;

fs::path scratch(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("qcar-diagnose-test-" + std::to_string(getpid()));
  fs::create_directories(d);
  return d / name;
}

recorder::MeasuredData friction_record(double duration) {
  GenerateSpec g;
  g.truth = config::reference_params();
  g.truth.step_road.profile = {{0.5, 1, 0}, {2.0, -1, 0}, {3.5, 0, 0}};
  g.truth = with_hidden_effect(g.truth, "body_friction", 500.0, g.ua_rms);
  g.duration = duration;
  g.rate = 500.0;
  g.seed = 42;
  auto m = generate(g);
  m.origin = "pipeline test";
  return m;
}

// A fast diagnosis (two candidates) for the contract and report tests.
const Result& quick_result() {
  static const Result r = [] {
    Options o;
    o.only = {"body_friction", "body_mass"};
    return run_diagnosis(friction_record(5.0), plant::Mode::Passive, config::reference_params(), o);
  }();
  return r;
}

void run_cli(const std::vector<std::string>& args) {
  CLI::App app;
  add_diagnose_command(app);
  std::vector<std::string> rev(args.rbegin(), args.rend());
  app.parse(rev);
}

TEST(Replay, StartsAtRestAndFollowsTheInput) {
  const auto m = friction_record(3.0);
  const auto in = make_replay_input(m, plant::Mode::Passive);
  const auto tr = replay(config::reference_params(), in, 200, true);
  EXPECT_EQ(tr.rows, 200u);
  EXPECT_EQ(tr.at(Channel::Xb).size(), 200u);
  // At rest in static equilibrium with the road at its first sample.
  EXPECT_NEAR(tr.at(Channel::Xb)[0], m.col("xr")[0], 1e-12);
  EXPECT_NEAR(tr.at(Channel::Xw)[0], m.col("xr")[0], 1e-12);
  // Slopes: centred differences, one-sided at the ends.
  const std::vector<double> t = {0, 1, 2, 3}, y = {0, 1, 4, 9};
  const auto d = hermite_slopes(t, y);
  EXPECT_DOUBLE_EQ(d[0], 1.0);
  EXPECT_DOUBLE_EQ(d[1], 2.0);
  EXPECT_DOUBLE_EQ(d[2], 4.0);
  EXPECT_DOUBLE_EQ(d[3], 5.0);
}

TEST(Replay, AgreesWithSimulateInputsBitForBit) {
  // The same input interpolation as `qcar simulate --inputs`, both hold modes.
  for (bool zoh : {false, true}) {
    GenerateSpec g;
    g.mode = plant::Mode::Active;
    g.truth = config::reference_params();
    g.road = "iso:D:50:2";
    g.duration = 1.0;
    g.rate = 500.0;
    g.ua_zoh = zoh;
    const auto m = generate(g);
    const auto ours = replay(config::reference_params(), make_replay_input(m, plant::Mode::Active));
    const auto lead = sim::simulate_inputs(config::reference_params(), plant::Mode::Active, m);
    for (Channel c : {Channel::Xb, Channel::Xw, Channel::Fhyd, Channel::P1, Channel::Xs})
      for (std::size_t i = 0; i < m.rows(); ++i)
        ASSERT_EQ(ours.at(c)[i], lead.col(to_string(c))[i]) << to_string(c) << " row " << i << " zoh " << zoh;
  }
}

// A trial point of the friction fit on the 20 s benchmark record whose
// applied force sits at the breakaway level: once it alternated stick and
// slip phases of zero length (4.7 million root events, 18 s for one
// replay); the force resolution keeps it to real stick/slip transitions.
TEST(Replay, FrictionAtTheBreakawayLevelDoesNotChatter) {
  GenerateSpec g;
  g.truth = config::reference_params();
  g.truth.step_road.profile = {{1, 1, 0}, {4, -1, 0}, {7, 0, 0}};
  g.truth.step_road.duration = 8.0;
  g.truth = with_hidden_effect(g.truth, "body_friction", 1000.0, g.ua_rms);
  g.duration = 8.0;
  g.rate = 1000.0;
  g.seed = 1;
  const auto m = generate(g);
  auto p = config::reference_params();
  p.friction.model = config::FrictionModel::Stribeck;
  p.friction.coulomb_force = 19.09;
  p.friction.static_force = p.friction.breakaway_force = 33.36;
  p.friction.stribeck_speed = 0.02972;
  p.friction.viscous_coefficient = 35.26;
  p.simulation.rtol = 1e-5;
  const auto tr = replay(p, make_replay_input(m, plant::Mode::Passive));
  EXPECT_GT(tr.stats.root_events, 10);    // it does stick and slip
  EXPECT_LT(tr.stats.root_events, 2000);  // ... but not in zero-length phases
  EXPECT_LT(tr.stats.steps, 20 * static_cast<long>(m.rows()));
}

TEST(BadInput, ModeThatDoesNotMatchTheColumnsIsRefused) {
  auto m = friction_record(3.0);
  EXPECT_THROW(resolve_mode(m, std::string("active")), InputError);  // file says passive
  m.mode.reset();
  EXPECT_THROW(resolve_mode(m, std::string("active")), InputError);  // no ua column
  EXPECT_THROW(resolve_mode(m, std::nullopt), InputError);           // no mode at all
  EXPECT_EQ(resolve_mode(m, std::string("passive")), plant::Mode::Passive);
}

TEST(BadInput, TooShortToSplitIsRefusedWithoutOutput) {
  auto m = friction_record(0.8);  // 401 rows
  const auto csv = scratch("short.csv"), json = scratch("short.json");
  recorder::write_measured_csv(csv.string(), m);
  try {
    run_cli({"diagnose", csv.string(), "--json", json.string(), "--quiet"});
    FAIL() << "a record too short to split was accepted";
  } catch (const cli::UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("too short"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(json));
}

TEST(BadInput, BrokenFileIsRefusedWithoutOutput) {
  const auto csv = scratch("broken.csv"), json = scratch("broken.json"), html = scratch("broken.html");
  std::ofstream(csv) << "# format: qcar-measured/1\n# mode: passive\nt,xr,xb\n0,0,0\n0.001,0,abc\n";
  EXPECT_THROW(run_cli({"diagnose", csv.string(), "--json", json.string(), "--report", html.string(), "--quiet"}),
               cli::UsageError);
  EXPECT_FALSE(fs::exists(json));
  EXPECT_FALSE(fs::exists(html));
}

TEST(BadInput, ModeMismatchOnTheCommandLineIsRefused) {
  const auto csv = scratch("passive.csv"), json = scratch("mismatch.json");
  recorder::write_measured_csv(csv.string(), friction_record(3.0));
  EXPECT_THROW(run_cli({"diagnose", csv.string(), "--mode", "active", "--json", json.string(), "--quiet"}),
               cli::UsageError);
  EXPECT_FALSE(fs::exists(json));
}

TEST(Contract, JsonHasEveryKeyOfTheIssue) {
  const auto& r = quick_result();
  const auto j = nlohmann::json::parse(to_json(r));
  ASSERT_TRUE(j.contains("verdict"));
  EXPECT_TRUE(j["verdict"] == "explained" || j["verdict"] == "unexplained" || j["verdict"] == "nothing_missing");
  for (const char* k : {"rms", "noise_floor", "whiteness_p"}) {
    ASSERT_TRUE(j["baseline"].contains(k)) << k;
    EXPECT_TRUE(j["baseline"][k].contains("xb")) << k;
    EXPECT_TRUE(j["baseline"][k].contains("xw")) << k;
  }
  ASSERT_TRUE(j["causes"].is_array());
  ASSERT_FALSE(j["causes"].empty());
  EXPECT_EQ(j["causes"][0]["name"], "body_friction");
  for (const char* k : {"name", "params", "statistic", "gain_pct", "evidence"}) EXPECT_TRUE(j["causes"][0].contains(k)) << k;
  EXPECT_GT(j["causes"][0]["gain_pct"].get<double>(), 0.0);
  EXPECT_NE(j["causes"][0]["evidence"].get<std::string>().find("Coulomb level"), std::string::npos);
  EXPECT_TRUE(j["extended_model"]["effects"].is_array());
  EXPECT_TRUE(j["extended_model"].contains("params"));
  for (const char* k : {"rms_before", "rms_after", "improvement_pct", "segment"}) EXPECT_TRUE(j["gain"].contains(k)) << k;
  EXPECT_GT(j["gain"]["improvement_pct"]["xb"].get<double>(), 0.0);
  EXPECT_NEAR(j["gain"]["segment"]["start_s"].get<double>(), r.segment.heldout_begin_s, 1e-12);
}

// Both residual tests, for the baseline and the extended model, in the
// JSON: lags, values, the 99 % band; the noise model per sensor.
TEST(Contract, JsonHasBothResidualTestsAndTheNoiseModel) {
  const auto& r = quick_result();
  const auto j = nlohmann::json::parse(to_json(r));
  for (const char* part : {"baseline", "extended"}) {
    ASSERT_TRUE(j[part].contains("residual_tests")) << part;
    for (const char* ch : {"xb", "xw"}) {
      const auto& t = j[part]["residual_tests"][ch];
      ASSERT_TRUE(t.contains("whiteness")) << part << " " << ch;
      EXPECT_EQ(t["whiteness"]["lags"].size(), t["whiteness"]["values"].size());
      EXPECT_EQ(t["whiteness"]["lags"][0].get<int>(), 1);
      EXPECT_GT(t["whiteness"]["bound99"].get<double>(), 0.0);
      ASSERT_EQ(t["independence"].size(), 1u);  // passive: the road
      EXPECT_EQ(t["independence"][0]["input"], "xr");
      EXPECT_EQ(t["independence"][0]["lags"][0].get<int>(), -25);
      EXPECT_EQ(t["independence"][0]["values"].size(), 51u);
    }
  }
  // Friction the baseline lacks leaves structure the extended model does not.
  EXPECT_GT(j["baseline"]["residual_tests"]["xb"]["whiteness"]["outside_band"].get<int>(),
            j["extended"]["residual_tests"]["xb"]["whiteness"]["outside_band"].get<int>());
  ASSERT_TRUE(j["noise_model"].is_array());
  ASSERT_EQ(j["noise_model"].size(), r.channels.size() + 1);  // the road sensor, then each channel
  EXPECT_EQ(j["noise_model"][0]["channel"], "xr");
  for (const auto& n : j["noise_model"]) EXPECT_GT(n["floor"].get<double>(), 0.0);
  const std::string html = render_report(r);
  EXPECT_NE(html.find("id=\"residual-tests\""), std::string::npos);
  EXPECT_NE(html.find("diag-xb-xcorr-xr"), std::string::npos);
}

// The steps run_diagnosis is made of, called one by one, give its result.
TEST(Steps, PlanFitSelectJudgeGiveTheDiagnosis) {
  Options o;
  o.only = {"body_friction", "body_mass"};
  const auto m = friction_record(5.0);
  auto plan = plan_diagnosis(m, plant::Mode::Passive, config::reference_params(), o);
  ASSERT_EQ(plan->catalogue.size(), 3u);  // both friction forms and the mass
  EXPECT_EQ(plan->data.input, &plan->input);
  EXPECT_EQ(plan->data.noise.size(), plan->res.channels.size());
  EXPECT_GT(plan->S0, 0.0);
  const auto round1 = fit_candidates(*plan);
  ASSERT_EQ(round1.size(), 3u);
  const Selection sel = select_effects(*plan, round1);
  ASSERT_FALSE(sel.chosen.effects.empty());
  EXPECT_EQ(sel.chosen.effects.front()->name, "body_friction");
  EXPECT_LT(sel.S, plan->S0);
  const Result r = judge_result(*plan, sel);
  const Result& whole = quick_result();
  EXPECT_EQ(r.verdict, whole.verdict);
  ASSERT_EQ(r.causes.size(), whole.causes.size());
  for (std::size_t i = 0; i < r.causes.size(); ++i) EXPECT_EQ(r.causes[i].name, whole.causes[i].name);
  EXPECT_NEAR(r.extended_heldout_cost, whole.extended_heldout_cost, 1e-9 * whole.extended_heldout_cost);
}

TEST(Contract, ExtendedParamsReloadWithTheEffect) {
  const auto& r = quick_result();
  const auto p = scratch("extended.toml");
  std::ofstream(p) << config::to_toml(r.extended_params);
  const auto back = config::load_params_file(p.string());
  EXPECT_EQ(back.friction.model, config::FrictionModel::Stribeck);
  EXPECT_NEAR(back.friction.coulomb_force, r.extended_params.friction.coulomb_force,
              1e-9 * r.extended_params.friction.coulomb_force);
}

TEST(Report, RendersInHeadlessChromiumWithItsPlots) {
  const auto& r = quick_result();
  const std::string html = render_report(r);
  EXPECT_NE(html.find("<svg"), std::string::npos);
  EXPECT_EQ(html.find("src=\"http"), std::string::npos);  // self-contained
  const auto page = scratch("report.html");
  std::ofstream(page) << html;
  if (std::system("command -v chromium >/dev/null 2>&1") != 0) GTEST_SKIP() << "chromium is not installed";
  const auto dom = scratch("dom.html");
  const std::string cmd = "chromium --headless --no-sandbox --disable-gpu --virtual-time-budget=5000 --dump-dom 'file://" +
                          page.string() + "' > '" + dom.string() + "' 2>/dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::stringstream ss;
  ss << std::ifstream(dom).rdbuf();
  const std::string out = ss.str();
  const auto pos = out.find("data-rendered-plots=\"");
  ASSERT_NE(pos, std::string::npos) << "the page's check did not run";
  const int plots = std::stoi(out.substr(pos + 21));
  // Per channel a time history and a residual, plus the explaining variable and the friction hysteresis.
  EXPECT_GE(plots, 2 * static_cast<int>(r.channels.size()) + 2) << plots;
  EXPECT_NE(out.find("id=\"ranking\""), std::string::npos);
}

}  // namespace
}  // namespace qcar::diagnose
