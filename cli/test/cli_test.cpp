// The common options: one spelling everywhere, --controller as --law's alias,
// --json [FILE] writing atomically, a bad parameter file as UsageError.
#include "qcar/cli/cli.h"

#include <filesystem>
#include <fstream>
#include <sstream>

#include <CLI/CLI.hpp>
#include <gtest/gtest.h>

#include "qcar/cli/params.h"
#include "qcar/cli/realtime.h"

namespace qc = qcar::cli;

namespace {
void parse(CLI::App& app, std::vector<std::string> args) {
  std::reverse(args.begin(), args.end());
  app.parse(args);
}
}  // namespace

TEST(CommonOptions, EveryOptionParsesIntoItsField) {
  CLI::App app;
  qc::CommonOptions o;
  qc::add_common_options(app, o, qc::kDds | qc::kParams | qc::kPreset | qc::kRate | qc::kRig | qc::kName | qc::kQuiet | qc::kLaw);
  parse(app, {"--domain", "17", "--timing", "realtime", "--transport", "udp", "--profiles", "p.xml", "--params", "x.toml",
              "--preset", "paper-design", "--rate", "500", "--rig", "3", "--name", "n1", "--quiet", "--law", "lqr"});
  EXPECT_EQ(o.domain, 17);
  EXPECT_EQ(o.timing, "realtime");
  EXPECT_EQ(o.transport, "udp");
  EXPECT_EQ(o.profiles, "p.xml");
  EXPECT_EQ(o.params, "x.toml");
  EXPECT_EQ(o.preset, "paper-design");
  EXPECT_DOUBLE_EQ(o.rate, 500);
  EXPECT_EQ(o.rig, 3u);
  EXPECT_EQ(o.name, "n1");
  EXPECT_TRUE(o.quiet);
  EXPECT_EQ(o.law, "lqr");
}

TEST(CommonOptions, ControllerIsAnAliasOfLaw) {
  CLI::App app;
  qc::CommonOptions o;
  qc::add_common_options(app, o, qc::kLaw);
  parse(app, {"--controller", "skyhook"});
  EXPECT_EQ(o.law, "skyhook");
}

TEST(CommonOptions, OnlyTheAskedOptionsExistAndBadValuesAreRefused) {
  CLI::App app;
  qc::CommonOptions o;
  qc::add_common_options(app, o, qc::kTiming);
  EXPECT_THROW(parse(app, {"--domain", "3"}), CLI::ParseError);
  CLI::App app2;
  qc::add_common_options(app2, o, qc::kTiming | qc::kDomain);
  EXPECT_THROW(parse(app2, {"--timing", "fast"}), CLI::ParseError);
  CLI::App app3;
  qc::add_common_options(app3, o, qc::kDomain);
  EXPECT_THROW(parse(app3, {"--domain", "500"}), CLI::ParseError);
}

TEST(JsonOption, AloneMeansStdoutAndWithAFileWritesItAtomically) {
  CLI::App app;
  qc::JsonOutput out;
  bool quiet = false;
  qc::add_json_option(app, out);
  app.add_flag("--quiet", quiet);
  parse(app, {"--json", "--quiet"});
  EXPECT_TRUE(out.on);
  EXPECT_TRUE(out.file.empty());
  EXPECT_TRUE(quiet);

  const auto dir = std::filesystem::temp_directory_path() / ("qcar_cli_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  qc::JsonOutput f{true, (dir / "a.json").string()};
  f.write("{\"k\": 1}");
  std::ifstream in(f.file);
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_EQ(ss.str(), "{\"k\": 1}\n");
  qc::JsonOutput bad{true, (dir / "no-such-dir" / "a.json").string()};
  EXPECT_THROW(bad.write("{}"), std::runtime_error);
  EXPECT_FALSE(std::filesystem::exists(dir / "no-such-dir"));
  std::filesystem::remove_all(dir);
}

TEST(Params, ABadFileOrPresetIsAUsageErrorNamingIt) {
  EXPECT_THROW(qc::load_params("/no/such/params.toml", "table"), qc::UsageError);
  EXPECT_THROW(qc::load_params("", "no-such-preset"), qc::UsageError);
  const auto p = qc::load_params("", "table");
  EXPECT_GT(p.simulation.control_rate, 0);
  try {
    qc::load_params("/no/such/params.toml", "table");
  } catch (const qc::UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("/no/such/params.toml"), std::string::npos) << e.what();
  }
}

// CPU lists as --cpus and the scenarios' cpus keys take them: ranges and
// items merged, sorted, each once; bad syntax and CPUs this process may not
// use are usage errors naming the option and the list.
TEST(RealtimeCpuList, ParsesRangesAndRefusesWhatCannotBeHad) {
  EXPECT_EQ(qc::parse_cpu_list("0"), (std::vector<int>{0}));
  const long n = sysconf(_SC_NPROCESSORS_ONLN);
  if (n >= 2) {
    EXPECT_EQ(qc::parse_cpu_list("1,0-1,0"), (std::vector<int>{0, 1}));
  }
  for (const std::string bad : {"", "a", "0-", "-1", "1-0", "0,,1", "99999", "1023"}) {
    try {
      qc::parse_cpu_list(bad, "plant.cpus");
      ADD_FAILURE() << "'" << bad << "' was accepted";
    } catch (const qc::UsageError& e) {
      EXPECT_NE(std::string(e.what()).find("plant.cpus '" + bad + "'"), std::string::npos) << e.what();
    }
  }
}

TEST(RealtimeCpuList, TheOptionsAreCommonOptions) {
  CLI::App app;
  qc::CommonOptions o;
  qc::add_common_options(app, o, qc::kRealtime);
  parse(app, {"--rt-priority", "80", "--cpus", "0"});
  EXPECT_EQ(o.rt_priority, 80);
  EXPECT_EQ(o.cpus, "0");
  CLI::App app2;
  qc::CommonOptions o2;
  qc::add_common_options(app2, o2, qc::kRealtime);
  EXPECT_THROW(parse(app2, {"--rt-priority", "100"}), CLI::ParseError);
  EXPECT_EQ(qc::apply_realtime({}), "");  // nothing asked: nothing done
}
