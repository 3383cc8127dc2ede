// `cmake --install` to a temporary prefix gives a working qcar: every
// executable that is built is installed, every shipped example scenario runs
// from the installed tree with the build tree out of reach, and the SDK
// builds the out-of-tree example, whose plugin runs in the installed qcar and
// equals the built-in skyhook bit for bit.
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <algorithm>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "qcar/idl/dds.h"
#include "qcar/recorder/measured_csv.h"
#include "qcar/test/support.h"

namespace fs = std::filesystem;

namespace {

using qcar::test::slurp;

/// Runs a shell command, its output to `log`; the exit status.
int sh(const std::string& cmd, const std::string& log) {
  const int r = std::system((cmd + " >" + log + " 2>&1").c_str());
  return WIFEXITED(r) ? WEXITSTATUS(r) : 128;
}

/// The shell's single-quoted form of s (a quote inside becomes '\'').
std::string q(const std::string& s) {
  std::string r(1, '\'');
  for (char c : s) r += c == '\'' ? std::string("'\\''") : std::string(1, c);
  r += '\'';
  return r;
}
std::string q(const fs::path& p) { return q(p.string()); }
std::string q(const char* s) { return q(std::string(s)); }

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

/// The installed tree in `prefix`, or "" when the install failed (log in `log`).
bool install_into(const fs::path& prefix, const fs::path& log) {
  return sh(q(QCAR_CMAKE_COMMAND) + " --install " + q(QCAR_BUILD_DIR) + " --prefix " + q(prefix), log.string()) == 0;
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> v;
  std::string cur;
  for (char c : s) {
    if (c == sep) {
      v.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  if (!cur.empty()) v.push_back(cur);
  return v;
}

/// A scenario has a [run] table or a [[controller]] (the examples folder
/// also ships the parameter and law files the scenarios name).
bool is_scenario(const fs::path& p) {
  std::ifstream f(p);
  for (std::string line; std::getline(f, line);)
    if (line.rfind("[run]", 0) == 0 || line.rfind("[[controller]]", 0) == 0) return true;
  return false;
}

TEST(Install, EveryBuiltExecutableIsInstalled) {
  const fs::path tmp = fs::temp_directory_path() / ("qcar_install_exe_" + std::to_string(getpid()));
  fs::remove_all(tmp);
  const fs::path prefix = tmp / "prefix", log = tmp / "log.txt";
  fs::create_directories(tmp);
  ASSERT_TRUE(install_into(prefix, log)) << slurp(log);
  const auto exes = split(QCAR_EXECUTABLES, ',');
  ASSERT_GE(exes.size(), 8u);
  for (const auto& e : exes) {
    EXPECT_TRUE(fs::exists(fs::path(QCAR_BUILD_DIR) / "bin" / e)) << e << " is not built";
    EXPECT_TRUE(fs::exists(prefix / "bin" / e)) << e << " is built but not installed";
  }
  // And nothing is built into bin/ that is not installed.
  for (const auto& f : fs::directory_iterator(fs::path(QCAR_BUILD_DIR) / "bin"))
    if (f.is_regular_file() && access(f.path().c_str(), X_OK) == 0)
      EXPECT_TRUE(fs::exists(prefix / "bin" / f.path().filename())) << f.path().filename() << " is not installed";
  if (!::testing::Test::HasFailure()) fs::remove_all(tmp);
}

// Every example scenario shipped in share/qcar/examples/scenarios runs from
// the installed tree alone: the build tree is hidden behind an empty tmpfs
// in a mount namespace of the test's own (as root), so a binary or a file
// found there would fail the run.
TEST(Install, EveryShippedScenarioRunsFromTheInstalledTreeOnly) {
  if (geteuid() != 0) GTEST_FAIL() << "needs root (a mount namespace hides the build tree); CTest label install";
  const fs::path tmp = fs::temp_directory_path() / ("qcar_install_run_" + std::to_string(getpid()));
  fs::remove_all(tmp);
  const fs::path prefix = tmp / "prefix", log = tmp / "log.txt";
  fs::create_directories(tmp);
  ASSERT_TRUE(install_into(prefix, log)) << slurp(log);
  std::vector<fs::path> scenarios;
  for (const auto& f : fs::directory_iterator(prefix / "share/qcar/examples/scenarios"))
    if (f.path().extension() == ".toml" && is_scenario(f.path())) scenarios.push_back(f.path());
  std::sort(scenarios.begin(), scenarios.end());
  ASSERT_GE(scenarios.size(), 5u);
  for (const auto& sc : scenarios) {
    const fs::path out = tmp / ("run-" + sc.stem().string());
    const std::string run = "QCAR_PROFILES= QCAR_BIN_DIR= " + q(prefix / "bin/qcar") + " run " + q(sc) +
                            " --duration 1.5 --out " + q(out) + " --domain " +
                            std::to_string(qcar::idl::private_domain(31));
    const std::string cmd = "unshare --mount --propagation private sh -c " +
                            q("mount -t tmpfs qcar-hidden '" + std::string(QCAR_BUILD_DIR) + "' && cd / && " + run);
    const int rc = sh(cmd, log.string());
    EXPECT_EQ(rc, 0) << sc.filename() << ":\n" << slurp(log);
    if (rc == 0)
      EXPECT_EQ(qcar::recorder::read_measured_csv((out / "signals.csv").string()).rows(), 1501u) << sc.filename();
  }
  // The hiding is real: the build tree's qcar cannot be reached that way.
  EXPECT_NE(sh("unshare --mount --propagation private sh -c " +
                   q("mount -t tmpfs qcar-hidden '" + std::string(QCAR_BUILD_DIR) + "' && test -x '" +
                     std::string(QCAR_BUILD_DIR) + "/bin/qcar'"),
               log.string()),
            0);
  if (!::testing::Test::HasFailure()) fs::remove_all(tmp);
}

}  // namespace
