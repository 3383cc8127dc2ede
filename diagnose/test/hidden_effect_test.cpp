// Hidden-effect tests (issue 5, item 8): the generator hides one effect (or
// two, or none) in measured data made by the plant library with sensor
// noise and quantisation; the diagnosis gets the data and the nominal model
// only - no hint - and must name the right cause first, fit its parameters
// within 20 %, gain on the held-out segment, and say nothing_missing on
// effect-free data. Short records (6 s at 500 Hz), fixed seeds.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "qcar/config/load.h"
#include "qcar/diagnose/diagnose.h"
#include "qcar/diagnose/generate.h"

namespace qcar::diagnose {
namespace {

constexpr double kRate = 500.0;
constexpr double kDuration = 6.0;

struct Scenario {
  plant::Mode mode = plant::Mode::Passive;
  std::vector<std::string> effects;
  std::string road = "step";
  std::uint64_t seed = 1;
};

config::Params truth_of(const Scenario& s, double ua_rms) {
  config::Params p = config::reference_params();
  // The paper's step input, compressed into the record: up, down, back.
  p.step_road.profile = {{0.5, 1, 0}, {2.5, -1, 0}, {4.5, 0, 0}};
  p.step_road.duration = kDuration;
  for (const auto& e : s.effects) p = with_hidden_effect(p, e, kRate, ua_rms);
  return p;
}

Result diagnose_scenario(const Scenario& s, config::Params* truth_out = nullptr) {
  GenerateSpec g;
  g.mode = s.mode;
  g.road = s.road;
  g.duration = kDuration;
  g.rate = kRate;
  g.seed = s.seed;
  g.truth = truth_of(s, g.ua_rms);
  if (truth_out) *truth_out = g.truth;
  auto m = generate(g);
  m.origin = "hidden-effect test";
  // The baseline knows nothing of the scenario: the nominal reference set.
  Options o;
  if (std::getenv("QCAR_DIAGNOSE_VERBOSE") != nullptr)
    o.progress = [](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); };
  return run_diagnosis(m, s.mode, config::reference_params(), o);
}

const NamedValue& named(const CandidateReport& c, const std::string& name) {
  for (const auto& p : c.params)
    if (p.name == name) return p;
  static const NamedValue none{};
  ADD_FAILURE() << c.name << " has no parameter " << name;
  return none;
}

double param(const CandidateReport& c, const std::string& name) {
  for (const auto& p : c.params)
    if (p.name == name) return p.value;
  ADD_FAILURE() << c.name << " has no parameter " << name;
  return NAN;
}

// Within rel of the truth, and never so wide that the band holds the
// nominal value the baseline started from (issue 13): at most half the
// distance between truth and nominal.
void expect_within(double fitted, double truth, double nominal, double rel, const std::string& what) {
  const double band = std::min(rel * std::abs(truth), 0.5 * std::abs(truth - nominal));
  EXPECT_NEAR(fitted, truth, band) << what << ": fitted " << fitted << ", truth " << truth << ", nominal " << nominal;
}

// The right cause first, a positive held-out gain on every compared channel
// that it affects, and a verdict of explained.
const CandidateReport& expect_cause(const Result& r, const std::string& name) {
  EXPECT_FALSE(r.causes.empty()) << r.summary;
  if (r.causes.empty()) {
    static CandidateReport none;
    return none;
  }
  EXPECT_EQ(r.causes.front().name, name) << r.summary;
  EXPECT_GT(r.causes.front().gain_pct, 0.0);
  EXPECT_LT(r.extended_heldout_cost, r.baseline_heldout_cost);
  EXPECT_EQ(r.verdict, Verdict::Explained) << r.summary;
  return r.causes.front();
}

TEST(HiddenEffectPassive, NothingMissingOnCleanData) {
  const auto r = diagnose_scenario({plant::Mode::Passive, {}, "step", 3});
  EXPECT_EQ(r.verdict, Verdict::NothingMissing) << r.summary;
  EXPECT_TRUE(r.causes.empty());
  for (const auto& c : r.baseline) EXPECT_LT(c.ratio, 1.25) << to_string(c.channel);
}

TEST(HiddenEffectPassive, BodyFrictionOnTheStepInput) {
  config::Params truth;
  const auto r = diagnose_scenario({plant::Mode::Passive, {"body_friction"}, "step", 4}, &truth);
  const auto& c = expect_cause(r, "body_friction");
  if (c.params.empty()) return;
  expect_within(param(c, "coulomb_force"), truth.friction.coulomb_force, config::reference_params().friction.coulomb_force, 0.2, "Coulomb level");
  expect_within(param(c, "coulomb_force") + param(c, "static_excess"), truth.friction.breakaway_force, config::reference_params().friction.breakaway_force, 0.2, "breakaway");
}

/// The five terms of eq. 9 as the body_friction candidate names them, with
/// their true values.
std::vector<std::pair<std::string, double>> eq9_terms(const config::Params& truth) {
  const auto& f = truth.friction;
  return {{"stribeck_level", f.stribeck_level},
          {"breakaway_force", f.breakaway_force},
          {"coulomb_coefficient", f.coulomb_coefficient},
          {"viscous_coefficient", f.viscous_coefficient},
          {"stribeck_speed", std::abs(f.stribeck_velocity)}};
}

double nominal_eq9(const std::string& name) {
  for (const auto& [n, v] : eq9_terms(config::reference_params()))
    if (n == name) return v;
  return NAN;
}

// The paper's own friction (eq. 9, its Coulomb term following Xw''), 20 %
// off the set's values: named, in that form, explained, with every term the
// data determine within 20 %. On the step input the body never sticks where
// the breakaway force matters, so that one may be reported as not determined.
TEST(HiddenEffectPassive, PaperGeneralFrictionOnTheStepInput) {
  config::Params truth;
  const auto r = diagnose_scenario({plant::Mode::Passive, {"body_friction_general"}, "step", 4}, &truth);
  ASSERT_FALSE(r.causes.empty()) << r.summary;
  const auto& c = r.causes.front();
  EXPECT_EQ(c.name, "body_friction") << r.summary;
  EXPECT_GT(c.gain_pct, 50.0) << r.summary;
  EXPECT_LT(r.extended_heldout_cost, r.baseline_heldout_cost);
  EXPECT_EQ(r.verdict, Verdict::Explained) << r.summary;
  // Every eq. 9 term within 20 %, or reported as not determined by these
  // data (never a wrong value presented as a finding); the level always.
  expect_within(param(c, "stribeck_level"), truth.friction.stribeck_level, config::reference_params().friction.stribeck_level, 0.2, "Ce");
  for (const auto& [name, value] : eq9_terms(truth)) {
    const auto& p = named(c, name);
    if (p.identified()) expect_within(p.value, value, nominal_eq9(name), 0.2, name);
    else EXPECT_NE(c.evidence.find(name), std::string::npos) << c.evidence;
  }
}

TEST(HiddenEffectPassive, PaperGeneralFrictionOnARandomRoad) {
  config::Params truth;
  const auto r = diagnose_scenario({plant::Mode::Passive, {"body_friction_general"}, "iso:C:20:11", 11}, &truth);
  ASSERT_FALSE(r.causes.empty()) << r.summary;
  const auto& c = r.causes.front();
  // A slow random road stops the body again and again: here the breakaway
  // force is determined too, and every eq. 9 term must be found.
  EXPECT_EQ(c.name, "body_friction") << r.summary;
  EXPECT_EQ(r.verdict, Verdict::Explained) << r.summary;
  for (const auto& [name, value] : eq9_terms(truth)) {
    const auto& p = named(c, name);
    EXPECT_TRUE(p.identified()) << name << ": " << c.evidence;
    expect_within(p.value, value, nominal_eq9(name), 0.2, name);
  }
}

TEST(HiddenEffectPassive, DamperAsymmetry) {
  config::Params truth;
  const auto r = diagnose_scenario({plant::Mode::Passive, {"damper_asymmetry"}, "iso:D:50:5", 5}, &truth);
  const auto& c = expect_cause(r, "damper_asymmetry");
  expect_within(param(c, "damper_compression_coefficient"), truth.effects.damper_compression_coefficient, config::reference_params().passive.damper_coefficient, 0.2, "bd comp");
}

TEST(HiddenEffectPassive, SpringNonlinearity) {
  config::Params truth;
  const auto r = diagnose_scenario({plant::Mode::Passive, {"spring_nonlinearity"}, "step", 6}, &truth);
  const auto& c = expect_cause(r, "spring_nonlinearity");
  expect_within(param(c, "spring_cubic"), truth.effects.spring_cubic, 0.0, 0.2, "ks3");
}

TEST(HiddenEffectPassive, TyreStiffness) {
  config::Params truth;
  const auto r = diagnose_scenario({plant::Mode::Passive, {"tyre_stiffness"}, "iso:D:100:7", 7}, &truth);
  const auto& c = expect_cause(r, "tyre_stiffness");
  expect_within(param(c, "tyre_stiffness"), truth.passive.tyre_stiffness, config::reference_params().passive.tyre_stiffness, 0.2, "kt");
}

TEST(HiddenEffectPassive, TyreLiftoff) {
  const auto r = diagnose_scenario({plant::Mode::Passive, {"tyre_liftoff"}, "iso:E:100:8", 8});
  expect_cause(r, "tyre_liftoff");
}

TEST(HiddenEffectPassive, BodyMass) {
  config::Params truth;
  const auto r = diagnose_scenario({plant::Mode::Passive, {"body_mass"}, "step", 9}, &truth);
  const auto& c = expect_cause(r, "body_mass");
  expect_within(param(c, "body_mass"), truth.passive.body_mass, config::reference_params().passive.body_mass, 0.2, "Mb");
}

TEST(HiddenEffectPassive, SensorDelay) {
  config::Params truth;
  const auto r = diagnose_scenario({plant::Mode::Passive, {"sensor_delay"}, "iso:D:100:10", 10}, &truth);
  const auto& c = expect_cause(r, "sensor_delay");
  // One delay hidden in both transducers: each channel's delay finds it.
  expect_within(param(c, "sensor_delay_xb"), truth.effects.sensor_delay, 0.0, 0.2, "xb delay");
  expect_within(param(c, "sensor_delay_xw"), truth.effects.sensor_delay, 0.0, 0.2, "xw delay");
}

TEST(HiddenEffectPassive, SensorGain) {
  config::Params truth;
  const auto r = diagnose_scenario({plant::Mode::Passive, {"sensor_gain"}, "step", 11}, &truth);
  const auto& c = expect_cause(r, "sensor_gain");
  if (c.params.empty()) return;
  expect_within(param(c, "sensor_gain_xb"), truth.effects.sensor_gain[1], 1.0, 0.01, "gain xb");
  expect_within(param(c, "sensor_gain_xw"), truth.effects.sensor_gain[2], 1.0, 0.01, "gain xw");
}

TEST(HiddenEffectPassive, TwoEffectsByForwardSelection) {
  config::Params truth;
  const auto r = diagnose_scenario({plant::Mode::Passive, {"body_mass", "tyre_stiffness"}, "iso:D:100:12", 12}, &truth);
  ASSERT_GE(r.causes.size(), 2u) << r.summary;
  std::vector<std::string> names = {r.causes[0].name, r.causes[1].name};
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"body_mass", "tyre_stiffness"})) << r.summary;
  EXPECT_EQ(r.verdict, Verdict::Explained) << r.summary;
  for (const auto& c : r.causes) {
    if (c.name == "body_mass") expect_within(param(c, "body_mass"), truth.passive.body_mass, config::reference_params().passive.body_mass, 0.2, "Mb");
    if (c.name == "tyre_stiffness") expect_within(param(c, "tyre_stiffness"), truth.passive.tyre_stiffness, config::reference_params().passive.tyre_stiffness, 0.2, "kt");
  }
}

Scenario active(std::vector<std::string> e, std::uint64_t seed) {
  return {plant::Mode::Active, std::move(e), "iso:D:50:" + std::to_string(seed), seed};
}

TEST(HiddenEffectActive, NothingMissingOnCleanData) {
  const auto r = diagnose_scenario(active({}, 21));
  EXPECT_EQ(r.verdict, Verdict::NothingMissing) << r.summary;
  EXPECT_TRUE(r.causes.empty());
}

TEST(HiddenEffectActive, ServovalveLag) {
  config::Params truth;
  const auto r = diagnose_scenario(active({"servovalve_lag"}, 22), &truth);
  const auto& c = expect_cause(r, "servovalve_lag");
  expect_within(param(c, "time_constant"), truth.servovalve.time_constant, config::reference_params().servovalve.time_constant, 0.2, "tau_a");
}

TEST(HiddenEffectActive, ValveDeadband) {
  config::Params truth;
  const auto r = diagnose_scenario(active({"valve_deadband"}, 23), &truth);
  const auto& c = expect_cause(r, "valve_deadband");
  expect_within(param(c, "valve_deadband"), truth.effects.valve_deadband, 0.0, 0.2, "dead band");
}

TEST(HiddenEffectActive, ActuatorLeakage) {
  config::Params truth;
  const auto r = diagnose_scenario(active({"actuator_leakage"}, 24), &truth);
  const auto& c = expect_cause(r, "actuator_leakage");
  expect_within(param(c, "leakage_resistance"), truth.actuator.leakage_resistance, config::reference_params().actuator.leakage_resistance, 0.2, "Ria");
}

TEST(HiddenEffectActive, BulkModulus) {
  config::Params truth;
  const auto r = diagnose_scenario(active({"bulk_modulus"}, 25), &truth);
  const auto& c = expect_cause(r, "bulk_modulus");
  expect_within(param(c, "bulk_modulus"), truth.actuator.bulk_modulus, config::reference_params().actuator.bulk_modulus, 0.2, "beta_e");
}

TEST(HiddenEffectActive, ActuatorFriction) {
  config::Params truth;
  const auto r = diagnose_scenario(active({"actuator_friction"}, 26), &truth);
  const auto& c = expect_cause(r, "actuator_friction");
  expect_within(param(c, "actuator_coulomb"), truth.effects.actuator_coulomb, 0.0, 0.2, "actuator Coulomb");
}

}  // namespace
}  // namespace qcar::diagnose

namespace qcar::diagnose {
namespace {

// Issue 16, item 3: a simulated run's own, noise-free output. Right verdict
// nothing_missing, said as such, and no cause listed (before: the floor was
// put at ~1e-14 m, rounding looked like 2.6e4 x the floor, and
// tyre_stiffness 9.2e5 +- 0.047 N/m was listed).
recorder::MeasuredData noise_free_record(plant::Mode mode, const std::vector<std::string>& effects) {
  GenerateSpec g;
  g.mode = mode;
  g.road = "iso:C:50:3";
  g.duration = 4.0;
  g.rate = kRate;
  g.seed = 3;
  g.truth = config::reference_params();
  for (const auto& e : effects) g.truth = with_hidden_effect(g.truth, e, kRate, g.ua_rms);
  for (const auto& c : {"xr", "xb", "xw", "ab", "fhyd", "p1", "p2", "xs"}) g.noise[c] = ColumnNoise{0.0, 0.0};
  auto m = generate(g);
  m.origin = "noise-free record";
  return m;
}

TEST(NoiseFree, PassiveOwnOutputIsNothingMissing) {
  const auto m = noise_free_record(plant::Mode::Passive, {});
  const auto r = run_diagnosis(m, plant::Mode::Passive, config::reference_params());
  EXPECT_TRUE(r.noise_free);
  EXPECT_EQ(r.verdict, Verdict::NothingMissing) << r.summary;
  EXPECT_TRUE(r.causes.empty());
  EXPECT_NE(r.summary.find("these data carry no measurement noise: residuals are at numerical precision"),
            std::string::npos) << r.summary;
}

TEST(NoiseFree, ActiveOwnOutputIsNothingMissing) {
  const auto m = noise_free_record(plant::Mode::Active, {});
  const auto r = run_diagnosis(m, plant::Mode::Active, config::reference_params());
  EXPECT_TRUE(r.noise_free);
  EXPECT_EQ(r.verdict, Verdict::NothingMissing) << r.summary;
  EXPECT_TRUE(r.causes.empty());
}

// Noise-free but with a hidden effect: not nothing_missing, and the cause is
// found; no listed cause has values indistinguishable from the baseline's.
TEST(NoiseFree, HiddenBodyMassIsFound) {
  const auto m = noise_free_record(plant::Mode::Passive, {"body_mass"});
  Options o;
  o.only = {"body_mass", "tyre_stiffness", "damper_asymmetry", "sensor_gain"};
  const auto r = run_diagnosis(m, plant::Mode::Passive, config::reference_params(), o);
  EXPECT_TRUE(r.noise_free);
  ASSERT_FALSE(r.causes.empty()) << r.summary;
  EXPECT_EQ(r.causes.front().name, "body_mass") << r.summary;
  const double mb = config::reference_params().passive.body_mass;
  EXPECT_NEAR(param(r.causes.front(), "body_mass"), 1.2 * mb, 0.02 * mb);
  for (const auto& c : r.causes)
    for (const auto& p : c.params) EXPECT_TRUE(c.rejected.empty()) << c.name << ": " << c.rejected << " " << p.name;
}

}  // namespace
}  // namespace qcar::diagnose
