// Recorded runs are right: real-time recording never hangs,
// export and re-simulation of a recording are exact, a run says what ran
// (provenance), parameter files may be partial overlays, `qcar record info`
// shows per-topic counts, losses and simulated time. Real processes through
// `qcar run` on a private domain; each wait bounded.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "qcar/idl/dds.h"
#include "qcar/idl/launch.h"
#include "qcar/recorder/mcap.h"
#include "qcar/recorder/measured_csv.h"

namespace qi = qcar::idl;
namespace fs = std::filesystem;
namespace mc = qcar::recorder::mcap;
using namespace std::chrono_literals;

#include "qcar/test/support.h"

using namespace qcar::test;

namespace {

int run(const std::vector<std::string>& args, const std::string& log, std::chrono::seconds timeout) {
  qi::Process p(bin("qcar"), args, log);
  const auto c = p.wait(timeout);
  if (!c) {
    ADD_FAILURE() << "qcar " << args.front() << " did not exit within " << timeout.count() << " s:\n" << slurp(log);
    return p.stop();
  }
  return *c;
}

std::map<std::string, std::string> metadata(const std::string& file, const std::string& name) {
  const auto bytes = mc::load_file(file);
  const mc::IndexedReader r(mc::ByteSpan(bytes.data(), bytes.size()), file);
  for (const auto& mi : r.metadata_indexes())
    if (mi.name == name) return r.read_metadata(mi).metadata;
  ADD_FAILURE() << file << ": no metadata record " << name;
  return {};
}

/// Keeps one core busy while it lives (the load a busy machine puts beside the run).
struct CpuLoad {
  std::atomic<bool> stop{false};
  std::thread t{[this] {
    volatile double x = 0;
    while (!stop) x = x + 1;
  }};
  ~CpuLoad() {
    stop = true;
    t.join();
  }
};

}  // namespace

// Item 1: 20 real-time recorded runs in a row, with one core kept busy: each
// ends by itself with every period run (before the fix, the plant waited for
// road sample 0 until it timed out in 7 of 11 tries).
TEST(RecordedRuns, RealtimeRecordingNeverHangs) {
  TempDir dir("qcar_rec_test_");
  CpuLoad load;
  const auto t0 = std::chrono::steady_clock::now();
  int missing_road = 0;
  for (int i = 0; i < 20; ++i) {
    SCOPED_TRACE("run " + std::to_string(i));
    const std::string out = dir / ("out" + std::to_string(i));
    const std::string file = dir / ("rt" + std::to_string(i) + ".mcap");
    const std::string log = dir / ("run" + std::to_string(i) + ".log");
    ASSERT_EQ(run({"run", "--timing", "realtime", "--duration", "0.5", "--record", file, "--out", out, "--quiet",
                   "--domain", std::to_string(qi::private_domain(211 + i)), "--profiles", QCAR_PROFILES_FILE},
                  log, 40s),
              0)
        << slurp(log) << slurp(out + "/plant.log");
    const auto sum = nlohmann::json::parse(slurp(out + "/summary.json"));
    EXPECT_EQ(sum["plant"]["periods"].get<int>(), 501) << sum.dump(2);
    EXPECT_EQ(sum["scenario"]["timing"].get<std::string>(), "realtime");
    // Every period ran (no wait for road sample 0). A road sample late on a
    // loaded machine is extrapolated and counted by the plant (shown); the
    // recorder, which may fall behind the road's keep-last 64 history, counts
    // what it lost.
    missing_road += sum["plant"]["missing_road"].get<int>();
    EXPECT_GT(sum["recording"]["topics"]["qcar/road"]["messages"].get<int>(), 60);
  }
  std::printf("20 real-time recorded runs of 0.5 s in %.1f s (road samples late at the plant: %d in all)\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), missing_road);
}

// Items 2, 3, 4 and 5: a nominal lockstep recording, exported, has one row
// per period with the ua applied over it; re-simulated open loop from the
// export it equals the plant's own signals.csv to 1e-9 m; `qcar diagnose`
// on the recording and on signals.csv finds nothing missing and says the
// data carry no measurement noise. The summary, the
// MCAP and the export say what ran; `qcar record info` shows per-topic
// counts, losses and simulated time.
TEST(RecordedRuns, LockstepExportResimulatesExactly) {
  TempDir dir("qcar_rec_test_");
  const std::string file = dir / "run.mcap";
  // An ISO road moves from t = 0 (the step road is flat for its first second).
  ASSERT_EQ(run({"run", "--duration", "2", "--road", "iso:D:100:7", "--record", file, "--out", dir / "out", "--quiet", "--json",
                 dir / "summary-copy.json", "--domain", std::to_string(qi::private_domain(241)), "--profiles",
                 QCAR_PROFILES_FILE},
                dir / "run.log", 90s),
            0)
      << slurp(dir / "run.log");
  const auto sig = qcar::recorder::read_measured_csv(dir / "out/signals.csv");
  ASSERT_EQ(sig.rows(), 2001u);
  ASSERT_EQ(run({"record", "export", file, "--out", dir / "export.csv"}, dir / "export.log", 30s), 0)
      << slurp(dir / "export.log");
  const auto exp = qcar::recorder::read_measured_csv(dir / "export.csv");
  ASSERT_EQ(exp.rows(), sig.rows()) << "one row per period";
  for (std::size_t k = 0; k < sig.rows(); ++k) {
    ASSERT_EQ(exp.col("t")[k], sig.col("t")[k]) << k;
    ASSERT_EQ(exp.col("ua")[k], sig.col("ua")[k]) << "ua of period " << k << " (the command applied over it)";
    ASSERT_EQ(exp.col("xb")[k], sig.col("xb")[k]) << k;
  }
  ASSERT_EQ(run({"simulate", "--inputs", dir / "export.csv", "--mode", "active", "--out", dir / "resim.csv"},
                dir / "sim.log", 60s),
            0)
      << slurp(dir / "sim.log");
  const auto re = qcar::recorder::read_measured_csv(dir / "resim.csv");
  ASSERT_EQ(re.rows(), sig.rows());
  double worst = 0;
  for (std::size_t k = 0; k < sig.rows(); ++k)
    for (const char* c : {"xb", "xw"}) worst = std::max(worst, std::abs(re.col(c)[k] - sig.col(c)[k]));
  double peak = 0;
  for (const double x : sig.col("xb")) peak = std::max(peak, std::abs(x));
  std::printf("re-simulated export vs signals.csv: max |dx| = %.3g m over %zu rows (peak |xb| %.3g m)\n", worst,
              sig.rows(), peak);
  EXPECT_GT(peak, 1e-4) << "the run must move for the comparison to mean anything";
  EXPECT_LT(worst, 1e-9);

  // Provenance: summary.json (the --json FILE copy is the same), MCAP, export header.
  const auto sum = nlohmann::json::parse(slurp(dir / "out/summary.json"));
  EXPECT_EQ(sum, nlohmann::json::parse(slurp(dir / "summary-copy.json")));
  const auto& prov = sum["provenance"];
  EXPECT_EQ(prov["params_file"].get<std::string>(), "built-in reference set");
  EXPECT_EQ(prov["params_differs"].get<std::string>(), "");
  EXPECT_EQ(prov["controller_law"].get<std::string>(), "pa");
  EXPECT_EQ(prov["controller_design_set"].get<std::string>(), "paper_design");
  EXPECT_EQ(prov["friction_model"].get<std::string>(), "none");
  EXPECT_EQ(prov["road"].get<std::string>(), "iso:D:100:7");
  EXPECT_EQ(prov["params_hash"].get<std::string>().rfind("fnv1a64:", 0), 0u);
  EXPECT_EQ(prov["controller_gains"].get<std::string>().front(), '[');
  const auto md = metadata(file, "qcar.provenance");
  for (const auto& [k, v] : prov.items()) EXPECT_EQ(md.at(k), v.get<std::string>()) << k;
  EXPECT_EQ(exp.metadata.at("params_hash"), prov["params_hash"].get<std::string>());
  EXPECT_EQ(sig.metadata.at("params_hash"), prov["params_hash"].get<std::string>());
  EXPECT_EQ(sig.metadata.at("controller_gains"), prov["controller_gains"].get<std::string>());

  // record info: per-topic counts, losses and simulated time.
  ASSERT_EQ(run({"record", "info", file, "--json", dir / "info.json"}, dir / "info.log", 30s), 0) << slurp(dir / "info.log");
  const auto info = nlohmann::json::parse(slurp(dir / "info.json"));
  bool saw_measurement = false;
  for (const auto& ch : info["channels"]) {
    if (ch["topic"] != "qcar/measurement") continue;
    saw_measurement = true;
    EXPECT_EQ(ch["sim_time_first_s"].get<double>(), 0.0);
    EXPECT_DOUBLE_EQ(ch["sim_time_last_s"].get<double>(), 2.0);
    EXPECT_EQ(ch["losses"]["lost"].get<int>(), 0);
    EXPECT_GE(ch["messages"].get<int>(), 2001);
  }
  EXPECT_TRUE(saw_measurement) << info.dump(2);

  // Diagnosing one's own recording: the recording's parameter set is the
  // baseline, the road velocity comes with the data, nothing is missing.
  for (const std::string& data : {file, std::string(dir / "out/signals.csv")}) {
    SCOPED_TRACE(data);
    const std::string json = data + ".diagnose.json";
    ASSERT_EQ(run({"diagnose", data, "--json", json, "--quiet"}, dir / "diagnose.log", 90s), 0)
        << slurp(dir / "diagnose.log");
    const auto d = nlohmann::json::parse(slurp(json));
    EXPECT_EQ(d["verdict"].get<std::string>(), "nothing_missing") << d.dump(2);
    EXPECT_TRUE(d["noise_free"].get<bool>());
    EXPECT_TRUE(d["causes"].empty()) << d["causes"].dump(2);
    EXPECT_NE(slurp(dir / "diagnose.log").find("carry no measurement noise"), std::string::npos)
        << slurp(dir / "diagnose.log");
  }
}

// Items 4 and 5: a partial parameter file (one key) is an overlay on the
// reference set; the run says which file, its hash and the value it changed.
TEST(RecordedRuns, PartialParameterFileAndItsProvenance) {
  TempDir dir("qcar_rec_test_");
  std::ofstream(dir / "heavier.toml") << "[passive]\nbody_mass = 260.0\n";
  ASSERT_EQ(run({"run", "--duration", "0.3", "--params", dir / "heavier.toml", "--mode", "passive", "--out",
                 dir / "out", "--quiet", "--domain", std::to_string(qi::private_domain(251)), "--profiles",
                 QCAR_PROFILES_FILE},
                dir / "run.log", 60s),
            0)
      << slurp(dir / "run.log");
  const auto sum = nlohmann::json::parse(slurp(dir / "out/summary.json"));
  const auto& prov = sum["provenance"];
  EXPECT_EQ(prov["params_file"].get<std::string>(), dir / "heavier.toml");
  EXPECT_EQ(prov["params_differs"].get<std::string>(), "passive.body_mass = 260");
  EXPECT_EQ(prov["controller_law"].get<std::string>(), "passive");
  EXPECT_EQ(sum["scenario"]["mode"].get<std::string>(), "passive");
  EXPECT_DOUBLE_EQ(sum["scenario"]["duration_s"].get<double>(), 0.3);
  // qcar diagnose takes the data's own parameter set as its baseline and says
  // so (the 0.3 s run is then too short to diagnose: bad input, after the line).
  const auto sig = qcar::recorder::read_measured_csv(dir / "out/signals.csv");
  EXPECT_EQ(sig.metadata.at("params_differs"), "passive.body_mass = 260");
  EXPECT_EQ(run({"diagnose", dir / "out/signals.csv"}, dir / "diag.log", 60s), 2);
  const auto diag = slurp(dir / "diag.log");
  EXPECT_NE(diag.find("baseline: the data's own parameter set (" + dir / "heavier.toml" + ", preset table, " +
                      prov["params_hash"].get<std::string>() + ")"),
            std::string::npos)
      << diag;
  EXPECT_NE(run({"diagnose", dir / "out/signals.csv", "--params", dir / "heavier.toml"}, dir / "diag2.log", 60s), 0);
  EXPECT_NE(slurp(dir / "diag2.log").find("(--params)"), std::string::npos) << slurp(dir / "diag2.log");
  // A bad override is bad input (2), with the option named.
  EXPECT_EQ(run({"run", "--road", "bumpy"}, dir / "bad.log", 30s), 2) << slurp(dir / "bad.log");
}
