// The plugin loader: the example plugin (examples/controller-plugin/) equals
// the built-in skyhook bit for bit; broken plugins are refused naming the
// file; a non-finite answer is never applied and is counted.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <random>

#include <gtest/gtest.h>

#include "qcar/config/load.h"
#include "qcar/controller/law.h"
#include "qcar/controller/plugin_law.h"

namespace {

namespace qc = qcar::controller;
const std::string kHook = std::string(QCAR_LAW_DIR) + "/qcar_law_hook.so";
std::string test_plugin(const std::string& n) { return std::string(QCAR_TEST_PLUGIN_DIR) + "/qcar_test_law_" + n + ".so"; }

std::string write_file(const std::string& name, const std::string& text) {
  const auto p = std::filesystem::temp_directory_path() / ("qcar_plugin_test_" + std::to_string(getpid()) + "_" + name);
  std::ofstream(p) << text;
  return p.string();
}

std::string error_of(const std::string& spec) {
  try {
    qc::make_law(spec, qcar::config::reference_params());
  } catch (const qc::PluginError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("(not a PluginError) ") + e.what();
  }
  return "(no exception)";
}

std::vector<qc::Measurement> random_measurements(int n) {
  std::mt19937 rng(7);
  std::normal_distribution<double> v(0, 0.3), x(0, 0.005), f(0, 300);
  std::vector<qc::Measurement> out;
  for (int k = 0; k < n; ++k) {
    qc::Measurement m;
    m.seq = static_cast<std::uint64_t>(k);
    m.t = k * 1e-3;
    m.vb = v(rng);
    m.vw = v(rng);
    m.fhyd = f(rng);
    m.xb = x(rng);
    m.xw = x(rng);
    m.xr = x(rng);
    out.push_back(m);
  }
  return out;
}

TEST(PluginLaw, ExampleHookPluginEqualsTheBuiltInSkyhookAndGroundhookBitForBit) {
  const auto p = qcar::config::reference_params();
  const std::string sky_cfg = write_file("sky.toml", "c_sky = 2500.0\nc_gnd = 0\nforce_bandwidth_hz = 12\n");
  const std::string sky_builtin = write_file("sky-builtin.toml", "c_sky = 2500.0\nforce_bandwidth_hz = 12\n");
  const std::string gnd_cfg = write_file("gnd.toml", "c_sky = 0\nc_gnd = 900\n");
  const std::string gnd_builtin = write_file("gnd-builtin.toml", "c_gnd = 900\n");
  struct Case {
    std::string plugin_cfg, builtin, builtin_cfg;
  };
  for (const Case& c : {Case{sky_cfg, "skyhook", sky_builtin}, Case{gnd_cfg, "groundhook", gnd_builtin}}) {
    auto plugin = qc::make_law("plugin:" + kHook, p, c.plugin_cfg);
    auto builtin = qc::make_law(c.builtin, p, c.builtin_cfg);
    EXPECT_EQ(plugin->name(), "plugin:hook");
    std::size_t differ = 0, nonzero = 0;
    for (const auto& m : random_measurements(2000)) {
      const auto a = plugin->update(m), b = builtin->update(m);
      differ += a.ua != b.ua || a.seq != b.seq || a.t != b.t;
      nonzero += a.ua != 0;
    }
    EXPECT_EQ(differ, 0u) << c.builtin;
    EXPECT_GT(nonzero, 1000u);
  }
}

TEST(PluginLaw, BrokenPluginsAreRefusedNamingTheFile) {
  const std::string missing = "/nonexistent/qcar_law_none.so";
  std::string e = error_of("plugin:" + missing);
  EXPECT_NE(e.find(missing), std::string::npos) << e;
  EXPECT_NE(e.find("cannot load"), std::string::npos) << e;

  e = error_of("plugin:" + test_plugin("no_entry"));
  EXPECT_NE(e.find(test_plugin("no_entry")), std::string::npos) << e;
  EXPECT_NE(e.find("no entry point qcar_law_entry"), std::string::npos) << e;

  e = error_of("plugin:" + test_plugin("bad_abi"));
  EXPECT_NE(e.find(test_plugin("bad_abi")), std::string::npos) << e;
  EXPECT_NE(e.find("ABI version 1001, this qcar loads ABI version 1"), std::string::npos) << e;

  const std::string now = write_file("nan-now.toml", "nan_from = 0\n");
  e = error_of("plugin:" + test_plugin("nan_law") + "@" + now);
  EXPECT_NE(e.find(test_plugin("nan_law")), std::string::npos) << e;
  EXPECT_NE(e.find("non-finite command"), std::string::npos) << e;

  const std::string unknown = write_file("hook-bad.toml", "c_skyy = 1\n");
  e = error_of("plugin:" + kHook + "@" + unknown);
  EXPECT_NE(e.find("create failed"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key 'c_skyy'"), std::string::npos) << e;

  EXPECT_NE(error_of("plugin:").find("plugin"), std::string::npos);
}

TEST(PluginLaw, NonFiniteCommandIsNeverAppliedAndIsCounted) {
  const auto p = qcar::config::reference_params();
  const std::string cfg = write_file("nan-later.toml", "gain = 50\nnan_from = 100\n");
  qc::PluginLaw law(test_plugin("nan_law"), p, cfg);
  std::uint64_t refused = 0;
  for (const auto& m : random_measurements(300)) {
    const auto c = law.update(m);
    ASSERT_TRUE(std::isfinite(c.ua)) << "period " << m.seq;
    if (m.seq < 100) {
      EXPECT_EQ(c.ua, -50 * m.vb);
      EXPECT_FALSE(c.refused);
    } else {
      EXPECT_EQ(c.ua, 0.0);  // the fallback, never the NaN
      EXPECT_TRUE(c.refused);
      ++refused;
    }
    EXPECT_EQ(c.seq, m.seq);
  }
  EXPECT_EQ(law.refused(), refused);
  EXPECT_EQ(refused, 200u);
}

}  // namespace
