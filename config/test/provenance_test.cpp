// Parameter-set provenance: the hash follows the values (not the file name),
// the differences name exactly what changed, and the one-line differences
// rebuild the same set (what `qcar diagnose` does with a recording's header).
#include <gtest/gtest.h>

#include "qcar/config/load.h"
#include "qcar/config/provenance.h"

using namespace qcar::config;

TEST(Provenance, HashFollowsTheValues) {
  const Params ref = reference_params();
  Params same = parse_params_overlay("", "other-name.toml");
  EXPECT_EQ(params_hash(ref), params_hash(same));
  EXPECT_EQ(params_hash(ref).rfind("fnv1a64:", 0), 0u);
  EXPECT_EQ(params_hash(ref).size(), 8u + 16u);
  same.passive.body_mass += 1e-9;
  EXPECT_NE(params_hash(ref), params_hash(same));
  EXPECT_NE(params_hash(ref), params_hash(apply_preset(ref, Preset::PaperDesign)));
}

TEST(Provenance, DifferencesNameWhatChangedAndRebuildTheSet) {
  EXPECT_TRUE(params_diff(reference_params()).empty());
  EXPECT_TRUE(params_diff(apply_preset(reference_params(), Preset::PaperDesign)).empty())
      << "the preset is reported apart, not as differences";
  const Params p = parse_params_overlay("[passive]\nbody_mass = 260.0\n[friction]\nmodel = \"stribeck\"\n", "f.toml");
  const auto d = params_diff(p);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d[0].key, "passive.body_mass");
  EXPECT_EQ(d[0].value, "260");
  EXPECT_EQ(d[0].reference, "240");
  EXPECT_EQ(d[1].key, "friction.model");
  const std::string line = diff_line(d);
  EXPECT_EQ(line, "passive.body_mass = 260; friction.model = \"stribeck\"");
  const Params again = parse_params_overlay(overlay_from_diff_line(line), "rebuilt");
  EXPECT_EQ(params_hash(again), params_hash(p));
  EXPECT_THROW(overlay_from_diff_line("passive.body_mass 260"), ConfigError);
  EXPECT_FALSE(qcar_version().empty());
  EXPECT_FALSE(qcar_commit().empty());
}
