// Issue 15 item 2: `cmake --install` to a temporary prefix gives a working
// qcar and an SDK that the out-of-tree example (installed with it) builds
// against; the plugin built there runs in the installed qcar and equals the
// built-in skyhook bit for bit.
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "qcar/idl/dds.h"
#include "qcar/recorder/measured_csv.h"

namespace fs = std::filesystem;

namespace {

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

/// Runs a shell command, its output to `log`; the exit status.
int sh(const std::string& cmd, const std::string& log) {
  const int r = std::system((cmd + " >" + log + " 2>&1").c_str());
  return WIFEXITED(r) ? WEXITSTATUS(r) : 128;
}

std::string q(const fs::path& p) {
  std::string s(1, '\'');
  s += p.string();
  s += '\'';
  return s;
}

TEST(Install, ExamplePluginBuildsAgainstTheInstalledSdkAndRunsInTheInstalledQcar) {
  const fs::path tmp = fs::temp_directory_path() / ("qcar_install_test_" + std::to_string(getpid()));
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  const fs::path prefix = tmp / "prefix", log = tmp / "log.txt";
  const std::string cmake = QCAR_CMAKE_COMMAND;

  ASSERT_EQ(sh(q(cmake) + " --install " + q(QCAR_BUILD_DIR) + " --prefix " + q(prefix), log.string()), 0) << slurp(log);
  for (const char* f : {"bin/qcar", "bin/qcar-plant", "bin/qcar-road", "bin/qcar-controller", "bin/qcar-recorder",
                        "bin/qcar-replay", "bin/qcar-live", "share/qcar/qcar_profiles.xml", "share/qcar/rig-parameters.toml",
                        "share/qcar/idl/qcar.idl", "include/qcar/sdk/law.h", "include/qcar/sdk/law.hpp",
                        "include/qcar/sdk/hook.hpp", "lib/cmake/qcar/qcarConfig.cmake",
                        "lib/cmake/qcar/qcarConfigVersion.cmake", "lib/cmake/qcar/qcarTargets.cmake",
                        "lib/qcar/laws/qcar_law_hook.so", "share/qcar/examples/controller-plugin/CMakeLists.txt",
                        "share/qcar/examples/scenarios/swap-plugin-lockstep.toml"})
    EXPECT_TRUE(fs::exists(prefix / f)) << f;

  // The example, from the install tree, against the installed package only.
  const fs::path ex = tmp / "example";
  ASSERT_EQ(sh(q(cmake) + " -S " + q(prefix / "share/qcar/examples/controller-plugin") + " -B " + q(ex) +
                   " -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH=" + q(prefix),
               log.string()),
            0)
      << slurp(log);
  ASSERT_EQ(sh(q(cmake) + " --build " + q(ex), log.string()), 0) << slurp(log);
  const fs::path so = ex / "qcar_law_hook.so";
  ASSERT_TRUE(fs::exists(so));

  // Its law in the installed qcar equals the installed qcar's built-in skyhook.
  std::ofstream(tmp / "plugin.toml") << "c_sky = 2800.0\nc_gnd = 0.0\n";
  std::ofstream(tmp / "sky.toml") << "c_sky = 2800.0\n";
  const std::string qcar = q(prefix / "bin/qcar");
  ASSERT_EQ(sh(qcar + " simulate --controller plugin:" + so.string() + " --law-config " + q(tmp / "plugin.toml") +
                   " --duration 1.6 --out " + q(tmp / "plugin.csv"),
               log.string()),
            0)
      << slurp(log);
  ASSERT_EQ(sh(qcar + " simulate --controller skyhook --law-config " + q(tmp / "sky.toml") + " --duration 1.6 --out " +
                   q(tmp / "sky.csv"),
               log.string()),
            0)
      << slurp(log);
  const auto a = qcar::recorder::read_measured_csv((tmp / "plugin.csv").string());
  const auto b = qcar::recorder::read_measured_csv((tmp / "sky.csv").string());
  ASSERT_EQ(a.rows(), 1601u);
  ASSERT_EQ(b.rows(), a.rows());
  std::size_t nonzero = 0;
  for (const char* c : {"ua", "xb", "xw", "fhyd"})
    for (std::size_t k = 0; k < a.rows(); ++k) ASSERT_EQ(a.col(c)[k], b.col(c)[k]) << c << " row " << k;
  for (double u : a.col("ua")) nonzero += u != 0;
  EXPECT_GT(nonzero, 500u);  // the step comes at 1 s
  EXPECT_EQ(a.metadata.at("controller"), "plugin:hook");

  // The installed plugin by its bare name, and the installed `qcar run` (it
  // finds its processes and QoS profiles in the prefix) with it, lockstep.
  std::ofstream(tmp / "run.toml") << "[run]\nduration = 0.3\n[[controller]]\nlaw = \"plugin:qcar_law_hook.so\"\n";
  ASSERT_EQ(sh("QCAR_PROFILES= " + qcar + " run " + q(tmp / "run.toml") + " --out " + q(tmp / "run") + " --domain " +
                   std::to_string(qcar::idl::private_domain(23)),
               log.string()),
            0)
      << slurp(log);
  EXPECT_EQ(qcar::recorder::read_measured_csv((tmp / "run/signals.csv").string()).rows(), 301u);
  if (!::testing::Test::HasFailure()) fs::remove_all(tmp);
}

}  // namespace
