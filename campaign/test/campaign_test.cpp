// Campaign files, designs and the sensitivity fit, without running jobs.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <set>

#include "qcar/campaign/aggregate.h"
#include "qcar/campaign/campaign.h"
#include "qcar/config/load.h"
#include "qcar/config/provenance.h"

namespace qcar::campaign {
namespace {

Campaign parse(const std::string& text) { return parse_campaign(text, "/tmp/t.toml", "/tmp"); }

// The error of parse + make_jobs ("" when none).
std::string error_of(const std::string& text) {
  try {
    make_jobs(parse(text));
  } catch (const CampaignError& e) {
    return e.what();
  }
  return "";
}

double num(const Job& j, std::size_t k) { return std::get<double>(j.factors[k].second); }

TEST(CampaignSpec, TheExampleIsAGridOfFiftyFourJobsInFileOrder) {
  const Campaign c = load_campaign(QCAR_SOURCE_DIR "/examples/campaigns/mass-and-road.toml");
  ASSERT_EQ(c.factors.size(), 4u);
  EXPECT_EQ(c.factors[0].key, "passive.body_mass");
  EXPECT_EQ(c.factors[3].key, "mode");
  EXPECT_EQ(c.factors[3].target, Target::Mode);
  const auto jobs = make_jobs(c);
  ASSERT_EQ(jobs.size(), 54u);
  EXPECT_EQ(jobs.front().id, "job-0001");
  EXPECT_EQ(jobs.back().id, "job-0054");
  // The first factor varies slowest, the last fastest.
  EXPECT_EQ(num(jobs[0], 0), 192.0);
  EXPECT_EQ(num(jobs[53], 0), 288.0);
  EXPECT_EQ(jobs[0].mode, "active");
  EXPECT_EQ(jobs[0].law, "pa");  // each mode's default law
  EXPECT_EQ(jobs[1].mode, "passive");
  EXPECT_EQ(jobs[1].law, "passive");
  EXPECT_EQ(jobs[0].road, "iso:B:30:1");
  EXPECT_EQ(jobs[53].road, "iso:D:130:1");
  EXPECT_EQ(c.out, QCAR_SOURCE_DIR "/examples/campaigns/mass-and-road.out");
}

TEST(CampaignSpec, AJobsParameterFileDiffersFromTheReferenceInItsFactorOnly) {
  const auto jobs = make_jobs(parse("[campaign]\n[factors]\npassive.body_mass = [201.5]\n"
                                    "controller.pole_assignment.damping_ratio = [0.9]\neffects.tyre_liftoff = [true]\n"
                                    "rate = [500]\n"));
  ASSERT_EQ(jobs.size(), 1u);
  const auto p = config::parse_params_overlay(jobs[0].params_toml, "job");
  EXPECT_EQ(p.passive.body_mass, 201.5);
  EXPECT_EQ(p.pole_assignment.damping_ratio, 0.9);
  EXPECT_TRUE(p.effects.tyre_liftoff);
  EXPECT_EQ(p.simulation.control_rate, 500.0);
  const auto d = config::params_diff(p, config::reference_params());
  ASSERT_EQ(d.size(), 4u) << config::diff_line(d);
  EXPECT_NE(jobs[0].params_hash, config::params_hash(config::reference_params()));
}

TEST(CampaignSpec, BadInputNamesTheKeyAndItsLine) {
  // An unknown parameter key is an error, not a silent no-op.
  EXPECT_EQ(error_of("[campaign]\ncommand = \"simulate\"\n[factors]\npassive.bodymass = [1.0, 2.0]\n"),
            "/tmp/t.toml:4: factors.passive.bodymass: unknown parameter key (not a key of the parameter file; "
            "docs/parameters.md)");
  EXPECT_NE(error_of("[campaign]\n[factors]\n\n[factors.effects]\nbogus = [1.0]\n").find("/tmp/t.toml:5: factors.effects.bogus: unknown parameter key"),
            std::string::npos);
  EXPECT_NE(error_of("[campaign]\n[factors]\nnosection.key = [1.0]\n").find(":3: factors.nosection.key: unknown parameter key"),
            std::string::npos);
  EXPECT_NE(error_of("[campaign]\ncolour = 3\n").find(":2: campaign.colour: unknown key"), std::string::npos);
  EXPECT_NE(error_of("[campaign]\n[base]\nroad = 5\n").find(":3: base.road: expected a string"), std::string::npos);
  // Distributions.
  const std::string mc = "[campaign]\ndesign = \"monte-carlo\"\nsamples = 10\n[factors]\n";
  EXPECT_NE(error_of(mc + "passive.body_mass = { distribution = \"gamma\", min = 1.0, max = 2.0 }\n")
                .find(":5: factors.passive.body_mass.distribution: unknown distribution 'gamma'"),
            std::string::npos);
  EXPECT_NE(error_of(mc + "passive.body_mass = { distribution = \"normal\", mean = 240.0 }\n").find("needs 'sd'"),
            std::string::npos);
  EXPECT_NE(error_of(mc + "passive.body_mass = { distribution = \"normal\", mean = 240.0, sd = 0.0 }\n").find(".sd: must be > 0"),
            std::string::npos);
  EXPECT_NE(error_of(mc + "passive.body_mass = { distribution = \"uniform\", min = 3.0, max = 2.0 }\n").find(".max: must be > min"),
            std::string::npos);
  EXPECT_NE(error_of(mc + "passive.body_mass = { distribution = \"normal\", mean = 240.0, sd = 5.0, min = 200.0 }\n")
                .find("needs both 'min' and 'max'"),
            std::string::npos);
  EXPECT_NE(error_of(mc + "passive.body_mass = { distribution = \"uniform\", min = 1.0, max = 2.0, sd = 1.0 }\n")
                .find("not a key of distribution 'uniform'"),
            std::string::npos);
  EXPECT_NE(error_of("[campaign]\n[factors]\npassive.body_mass = { distribution = \"uniform\", min = 1.0, max = 2.0 }\n")
                .find(":3: factors.passive.body_mass: a grid needs values"),
            std::string::npos);
  EXPECT_NE(error_of("[campaign]\ndesign = \"lhs\"\n").find("needs samples"), std::string::npos);
  // Values the parameter loader refuses name the factor, its line and the job.
  EXPECT_NE(error_of("[campaign]\n[factors]\npassive.body_mass = [240.0, -5.0]\n")
                .find("/tmp/t.toml:3: factors.passive.body_mass (job job-0002): job-0002 parameters: [passive] body_mass: "
                      "non-physical value -5"),
            std::string::npos);
  EXPECT_NE(error_of("[campaign]\n[factors]\nfriction.model = [\"none\", \"sticky\"]\n").find("'sticky' is not one of"),
            std::string::npos);
  EXPECT_NE(error_of("[campaign]\n[factors]\nlaw = [\"pa\", \"nosuch\"]\n").find(":3: factors.law (job job-0002): law 'nosuch'"),
            std::string::npos);
  EXPECT_NE(error_of("[campaign]\n[factors]\nroad.class = [\"B\", \"Q\"]\n").find("class 'Q': expected A..E"), std::string::npos);
  EXPECT_NE(error_of("[campaign]\nfigures = [\"aw_rms\", \"bogus\"]\n").find(":2: campaign.figures: unknown figure 'bogus'"),
            std::string::npos);
  EXPECT_NE(error_of("[campaign]\n[factors]\nrecording = [\"a.csv\"]\n").find("recording is a factor of diagnose campaigns only"),
            std::string::npos);
  EXPECT_NE(error_of("[campaign]\ncommand = \"compare-laws\"\n[factors]\nlaw = [\"pa\"]\n").find("not a factor of a 'compare-laws' campaign"),
            std::string::npos);
  EXPECT_NE(error_of("[campaign\n").find("not valid TOML"), std::string::npos);
}

TEST(CampaignDesign, MonteCarloIsDeterministicPerSeedAndFollowsItsDistributions) {
  const std::string text =
      "[campaign]\ndesign = \"monte-carlo\"\nsamples = 2000\nseed = SEED\n[factors]\n"
      "passive.body_mass = { distribution = \"uniform\", min = 200.0, max = 280.0 }\n"
      "passive.spring_stiffness = { distribution = \"normal\", mean = 28900.0, sd = 1500.0 }\n"
      "passive.tyre_stiffness = { distribution = \"normal\", mean = 9.2e5, sd = 1e5, min = 8.5e5, max = 9.4e5 }\n"
      "road.class = [\"A\", \"B\", \"C\", \"D\"]\n";
  auto with_seed = [&](const std::string& s) {
    std::string t = text;
    t.replace(t.find("SEED"), 4, s);
    const std::set<std::string> none;  // the design only, no parameter sets
    return make_jobs(parse(t), false, &none);
  };
  const auto a = with_seed("7"), b = with_seed("7"), c = with_seed("8");
  ASSERT_EQ(a.size(), 2000u);
  for (std::size_t i = 0; i < a.size(); ++i) ASSERT_EQ(a[i].factors, b[i].factors);
  EXPECT_NE(a[0].factors, c[0].factors);

  std::vector<double> m, k, kt;
  std::map<std::string, int> classes;
  for (const auto& j : a) {
    m.push_back(num(j, 0));
    k.push_back(num(j, 1));
    kt.push_back(num(j, 2));
    classes[std::get<std::string>(j.factors[3].second)]++;
  }
  const auto mean = [](const std::vector<double>& v) { return std::accumulate(v.begin(), v.end(), 0.0) / v.size(); };
  const auto sd = [&](const std::vector<double>& v) {
    const double mu = mean(v);
    double s = 0;
    for (double x : v) s += (x - mu) * (x - mu);
    return std::sqrt(s / (v.size() - 1));
  };
  EXPECT_GE(*std::min_element(m.begin(), m.end()), 200.0);
  EXPECT_LT(*std::max_element(m.begin(), m.end()), 280.0);
  EXPECT_NEAR(mean(m), 240.0, 2.0);             // sd of the mean: 23.1 / sqrt(2000) = 0.52
  EXPECT_NEAR(sd(m), 80.0 / std::sqrt(12.0), 1.0);
  EXPECT_NEAR(mean(k), 28900.0, 130.0);         // 1500 / sqrt(2000) = 34
  EXPECT_NEAR(sd(k), 1500.0, 80.0);
  // Truncated normal: inside the bounds, its mean pulled below 9.2e5 by the tighter upper bound.
  EXPECT_GE(*std::min_element(kt.begin(), kt.end()), 8.5e5);
  EXPECT_LE(*std::max_element(kt.begin(), kt.end()), 9.4e5);
  // mean + sd (phi(a) - phi(b)) / (Phi(b) - Phi(a)), a = -0.7, b = 0.2: 8.967e5 (its sd here: 600).
  EXPECT_NEAR(mean(kt), 8.967e5, 2500.0);
  EXPECT_EQ(classes.size(), 4u);
  for (const auto& [cl, n] : classes) EXPECT_NEAR(n, 500, 90) << cl;  // sd 19
}

TEST(CampaignDesign, LatinHypercubeHasOneSampleInEveryStratumOfEveryFactor) {
  const auto jobs = make_jobs(parse("[campaign]\ndesign = \"lhs\"\nsamples = 50\nseed = 3\n[factors]\n"
                                    "passive.body_mass = { distribution = \"uniform\", min = 200.0, max = 300.0 }\n"
                                    "passive.wheel_mass = { distribution = \"uniform\", min = 30.0, max = 50.0 }\n"),
                              false);
  ASSERT_EQ(jobs.size(), 50u);
  for (std::size_t k = 0; k < 2; ++k) {
    const double lo = k == 0 ? 200 : 30, hi = k == 0 ? 300 : 50;
    std::set<int> strata;
    for (const auto& j : jobs) strata.insert(static_cast<int>((num(j, k) - lo) / (hi - lo) * 50));
    EXPECT_EQ(strata.size(), 50u) << k;
  }
  // The two factors are not in the same order (the strata are shuffled per factor).
  int same = 0;
  for (const auto& j : jobs)
    same += static_cast<int>((num(j, 0) - 200) / 2) == static_cast<int>((num(j, 1) - 30) / 0.4);
  EXPECT_LT(same, 10);
}

TEST(CampaignDesign, GridLevelsSpanMinToMax) {
  const auto jobs = make_jobs(parse("[campaign]\n[factors]\npassive.body_mass = { min = 200.0, max = 280.0, levels = 5 }\n"), false);
  ASSERT_EQ(jobs.size(), 5u);
  EXPECT_EQ(num(jobs[0], 0), 200.0);
  EXPECT_EQ(num(jobs[2], 0), 240.0);
  EXPECT_EQ(num(jobs[4], 0), 280.0);
}

TEST(CampaignSensitivity, StandardisedRegressionRecoversKnownCoefficients) {
  // y = 3 x1 - 0.5 x2 + 0 x3 (+ small noise), x's independent: SRC_j = b_j sd(x_j) / sd(y).
  std::mt19937_64 g(11);
  std::normal_distribution<double> n01;
  std::vector<std::vector<double>> x(3);
  std::vector<double> y;
  for (int i = 0; i < 3000; ++i) {
    const double a = n01(g), b = 4 * n01(g), c = n01(g);
    x[0].push_back(a);
    x[1].push_back(b);
    x[2].push_back(c);
    y.push_back(3 * a - 0.5 * b + 0.01 * n01(g));
  }
  const auto s = standardised_regression(x, y);
  ASSERT_EQ(s.src.size(), 3u);
  const double sy = std::sqrt(9.0 + 4.0);  // var(3 a) + var(0.5 b) = 9 + 4
  EXPECT_NEAR(s.src[0], 3.0 / sy, 0.02);
  EXPECT_NEAR(s.src[1], -0.5 * 4 / sy, 0.02);
  EXPECT_NEAR(s.src[2], 0.0, 0.01);
  EXPECT_GT(s.r2, 0.999);
  // Too few rows for the fit: nothing.
  EXPECT_TRUE(standardised_regression({{1, 2}, {3, 4}}, {1, 2}).src.empty());
}

}  // namespace
}  // namespace qcar::campaign
