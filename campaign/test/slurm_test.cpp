// `qcar campaign run --engine slurm` on a real one-node Slurm cluster
// (campaign/test/slurm_cluster.sh, started and stopped by a CTest fixture
// as root): a 40-task array whose every result and whose aggregate equal
// `--engine local`'s, and a resume that submits only the missing jobs.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <thread>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "support.h"

namespace qcar::campaign::test {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

const char* kForty = R"([campaign]
name = "forty"
figures = ["aw_rms", "vdv", "travel_max", "travel_rms", "tyre_load_rms", "ua_max"]
[base]
road = "iso:C:80:4"
duration = 2.0
[factors]
passive.body_mass = { min = 192.0, max = 288.0, levels = 5 }
road.class = ["B", "C", "D", "E"]
law = ["pa", "passive"]
)";

class CampaignSlurm : public ::testing::Test {
 protected:
  void SetUp() override {
    // Never skipped: without root there is no cluster, and that is a failure to see.
    ASSERT_EQ(geteuid(), 0u) << "the Slurm campaign tests need root: the fixture (campaign/test/slurm_cluster.sh) starts "
                                "munged, slurmctld and slurmd as root; run ctest -L slurm as root";
    const char* conf = std::getenv("SLURM_CONF");
    ASSERT_TRUE(conf && fs::exists(conf)) << "SLURM_CONF is not set to the fixture's slurm.conf (run through ctest -L slurm)";
    const auto s = sh("sinfo -h -o %T");
    ASSERT_EQ(s.status, 0) << "sinfo failed: the test cluster is not up: " << s.err;
    ASSERT_NE(s.out.find("idle"), std::string::npos) << "the test node is not idle: " << s.out;
  }
};

TEST_F(CampaignSlurm, FortyTaskArrayEqualsTheLocalEngineJobByJobAndByteForByte) {
  const Scratch tmp("slurm");
  const std::string& dir = tmp.path;
  spit(dir + "/forty.toml", kForty);
  const auto local = sh(qcar() + " campaign run " + dir + "/forty.toml --out " + dir + "/local --jobs 2 --quiet --json");
  ASSERT_EQ(local.status, 0) << local.err;
  const auto slurm = sh(qcar() + " campaign run " + dir + "/forty.toml --out " + dir + "/slurm --engine slurm --per-task 1 "
                        "--time 00:05:00 --mem 500M --quiet --json");
  ASSERT_EQ(slurm.status, 0) << slurm.err;
  const auto s = json::parse(slurm.out);
  EXPECT_EQ(s["engine"], "slurm");
  EXPECT_EQ(s["jobs"], 40);
  EXPECT_EQ(s["ok"], 40);
  EXPECT_EQ(s["workers"], 40) << "one array of 40 tasks";
  EXPECT_FALSE(s["slurm_job"].get<std::string>().empty());
  // The array ran through Slurm: its tasks' output files and the task script are there.
  EXPECT_TRUE(fs::exists(dir + "/slurm/slurm/task-1.sh"));
  EXPECT_TRUE(fs::exists(dir + "/slurm/slurm/task-" + s["slurm_job"].get<std::string>() + "_39.out"));

  for (int i = 1; i <= 40; ++i) {
    const std::string id = fmt_id(i);
    const auto a = json::parse(slurp(dir + "/local/jobs/" + id + ".json"));
    const auto b = json::parse(slurp(dir + "/slurm/jobs/" + id + ".json"));
    EXPECT_EQ(b["provenance"]["engine"], "slurm") << id;
    EXPECT_EQ(a["provenance"]["engine"], "local") << id;
    EXPECT_EQ(b["status"], "ok") << id;
    EXPECT_EQ(a["factors"], b["factors"]) << id;
    EXPECT_EQ(a["figures"].dump(), b["figures"].dump()) << id;
    EXPECT_EQ(a["provenance"]["params_hash"], b["provenance"]["params_hash"]) << id;
  }
  EXPECT_EQ(slurp(dir + "/slurm/results.csv"), slurp(dir + "/local/results.csv"));
  EXPECT_EQ(slurp(dir + "/slurm/report.html"), slurp(dir + "/local/report.html"));

  // Resume on Slurm: with five results gone, one array for the five (one task: in-process jobs go ten to a
  // task by default), and the same aggregate.
  for (int i : {3, 11, 17, 28, 40}) fs::remove(dir + "/slurm/jobs/" + fmt_id(i) + ".json");
  fs::remove(dir + "/slurm/results.csv");
  const auto again = sh(qcar() + " campaign run " + dir + "/forty.toml --out " + dir + "/slurm --engine slurm --quiet --json");
  ASSERT_EQ(again.status, 0) << again.err;
  const auto r = json::parse(again.out);
  EXPECT_EQ(r["skipped"], 35);
  EXPECT_EQ(r["ran"], 5);
  EXPECT_EQ(r["workers"], 1);
  EXPECT_EQ(slurp(dir + "/slurm/results.csv"), slurp(dir + "/local/results.csv"));
}

TEST_F(CampaignSlurm, ACancelledArrayIsResumedToTheSameAggregate) {
  const Scratch tmp("slurm-cancel");
  const std::string& dir = tmp.path;
  spit(dir + "/forty.toml", kForty);
  const auto local = sh(qcar() + " campaign run " + dir + "/forty.toml --out " + dir + "/local --quiet");
  ASSERT_EQ(local.status, 0) << local.err;
  // Submit and return, cancel the array once a few tasks have finished.
  const auto sub = sh(qcar() + " campaign run " + dir + "/forty.toml --out " + dir + "/slurm --engine slurm --per-task 1 "
                      "--no-wait --quiet --json");
  ASSERT_EQ(sub.status, 0) << sub.err;
  const std::string job = json::parse(sub.out)["slurm_job"];
  // A second run while the array is queued waits for it (here: returns) instead of submitting the jobs again.
  const auto dup = sh(qcar() + " campaign run " + dir + "/forty.toml --out " + dir + "/slurm --engine slurm --no-wait --json");
  ASSERT_EQ(dup.status, 0) << dup.err;
  EXPECT_EQ(json::parse(dup.out)["slurm_job"], job);
  EXPECT_NE(dup.err.find("still queued"), std::string::npos) << dup.err;
  const auto t0 = std::chrono::steady_clock::now();
  while (result_count(dir + "/slurm") < 4 && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(90))
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_EQ(sh("scancel " + job).status, 0);
  while (!sh("squeue -h -j " + job).out.empty() && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(120))
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const std::size_t kept = result_count(dir + "/slurm");
  ASSERT_GE(kept, 4u);
  ASSERT_LT(kept, 40u) << "the array ended before the cancel";
  const auto st = json::parse(sh(qcar() + " campaign status " + dir + "/forty.toml --out " + dir + "/slurm --json").out);
  EXPECT_EQ(st["missing"].get<std::size_t>(), 40 - kept);

  const auto again = sh(qcar() + " campaign run " + dir + "/forty.toml --out " + dir + "/slurm --engine slurm --quiet --json");
  ASSERT_EQ(again.status, 0) << again.err;
  const auto r = json::parse(again.out);
  EXPECT_EQ(r["skipped"].get<std::size_t>(), kept);
  EXPECT_EQ(r["ok"], 40);
  EXPECT_EQ(slurp(dir + "/slurm/results.csv"), slurp(dir + "/local/results.csv"));
}

}  // namespace
}  // namespace qcar::campaign::test
