#include <gtest/gtest.h>

#include <string>
#include <utility>
#include <vector>

#include "qcar/config/load.h"

using namespace qcar::config;

namespace {
std::string ref() { return std::string(reference_toml_text()); }

std::string replace(std::string s, const std::string& from, const std::string& to) {
  auto pos = s.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  if (pos != std::string::npos) s.replace(pos, from.size(), to);
  return s;
}

void expect_refused(const std::string& text, const std::string& needle) {
  try {
    parse_params(text, "test.toml");
    FAIL() << "accepted a bad config, expected an error naming " << needle;
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}
}  // namespace

TEST(Config, ReferenceSetLoadsWithPaperValues) {
  Params p = reference_params();
  EXPECT_DOUBLE_EQ(p.passive.body_mass, 240.0);
  EXPECT_DOUBLE_EQ(p.passive.tyre_stiffness, 9.2e5);
  EXPECT_DOUBLE_EQ(p.actuator.chamber_volume, 7.13e-5);
  EXPECT_DOUBLE_EQ(p.servovalve.transducer_gains[2], 150.0);
  EXPECT_EQ(p.friction.model, FrictionModel::None);
  EXPECT_DOUBLE_EQ(p.iso_road.reference_psd.at('D'), 64e-6);
  EXPECT_EQ(p.iso_road.speeds_kmh.size(), 3u);
  EXPECT_EQ(p.pole_assignment.design_set, DesignSet::PaperDesign);
  EXPECT_FALSE(p.model.delta_alpha_geometry);
  EXPECT_DOUBLE_EQ(p.simulation.control_rate, 1000.0);
}

TEST(Config, PaperDesignPresetSubstitutes) {
  Params p = apply_preset(reference_params(), Preset::PaperDesign);
  EXPECT_DOUBLE_EQ(p.passive.tyre_stiffness, 2.8e5);
  EXPECT_DOUBLE_EQ(p.actuator.chamber_volume, 4.223e-4);
  EXPECT_TRUE(p.paper_design_applied);
}

TEST(Config, RefusesUnknownKey) {
  expect_refused(replace(ref(), "body_mass           = 240.0", "body_mass = 240.0\nbody_mas = 1.0"),
                 "[passive] body_mas: unknown key");
}

TEST(Config, RefusesUnknownSection) { expect_refused(ref() + "\n[bogus]\nx = 1\n", "[bogus]"); }

TEST(Config, RefusesMissingKey) {
  expect_refused(replace(ref(), "wheel_mass          = 40.0", ""), "[passive] wheel_mass: missing key");
}

TEST(Config, RefusesWrongType) {
  expect_refused(replace(ref(), "area                = 2.46e-4", "area = \"big\""),
                 "[actuator] area: expected a number");
}

TEST(Config, RefusesNegativeMass) {
  expect_refused(replace(ref(), "body_mass           = 240.0", "body_mass = -240.0"),
                 "[passive] body_mass: non-physical");
}

TEST(Config, RefusesZeroVolume) {
  expect_refused(replace(ref(), "chamber_volume      = 7.13e-5", "chamber_volume = 0.0"),
                 "[actuator] chamber_volume: non-physical");
}

TEST(Config, RefusesUnknownFrictionModel) {
  expect_refused(replace(ref(), "model               = \"none\"", "model = \"magic\""),
                 "[friction] model");
}

TEST(Config, RefusesSyntaxError) { expect_refused(ref() + "\n[passive\n", "TOML syntax error"); }

TEST(Config, RoundTripsThroughToml) {
  Params p = reference_params();
  p.friction.model = FrictionModel::General;
  p.effects.spring_cubic = 1.5e6;
  p.effects.sensor_gain = {1.0, 1.05, 0.97};
  Params q = parse_params(to_toml(p), "roundtrip");
  EXPECT_EQ(q.friction.model, FrictionModel::General);
  EXPECT_DOUBLE_EQ(q.effects.spring_cubic, 1.5e6);
  EXPECT_DOUBLE_EQ(q.effects.sensor_gain[1], 1.05);
  EXPECT_DOUBLE_EQ(q.passive.damper_coefficient, p.passive.damper_coefficient);
  EXPECT_EQ(q.step_road.profile.size(), p.step_road.profile.size());
  EXPECT_EQ(q.iso_road.n_waves, p.iso_road.n_waves);
}

TEST(Config, MissingFileNamesPath) {
  try {
    load_params_file("/nonexistent/params.toml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/params.toml"), std::string::npos);
  }
}

// A parameter file may be a partial overlay on the reference set.
TEST(Config, PartialFileIsAnOverlayOnTheReferenceSet) {
  const Params p = parse_params_overlay("[passive]\nbody_mass = 260.0\n", "heavier.toml");
  const Params ref = reference_params();
  EXPECT_DOUBLE_EQ(p.passive.body_mass, 260.0);
  EXPECT_DOUBLE_EQ(p.passive.wheel_mass, ref.passive.wheel_mass);
  EXPECT_DOUBLE_EQ(p.servovalve.transducer_gains[2], ref.servovalve.transducer_gains[2]);
  EXPECT_EQ(p.source, "heavier.toml");
  // Still refused: unknown keys and sections, wrong types, non-physical values, each naming the file.
  for (const auto& [text, needle] : std::vector<std::pair<std::string, std::string>>{
           {"[passive]\nbody_mas = 1.0\n", "heavier.toml: [passive] body_mas: unknown key"},
           {"[bogus]\nx = 1\n", "[bogus]"},
           {"[actuator]\narea = \"big\"\n", "[actuator] area: expected a number"},
           {"[passive]\nbody_mass = -1.0\n", "[passive] body_mass: non-physical"}}) {
    try {
      parse_params_overlay(text, "heavier.toml");
      ADD_FAILURE() << "accepted " << text;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  }
}
