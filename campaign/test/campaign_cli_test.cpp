// `qcar campaign` end to end with the real executable: figures against
// `qcar compare-laws`, resume after SIGKILL, retries, bad input, the report
// in headless Chromium.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include "dom.h"
#include "support.h"

namespace qcar::campaign::test {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

// Four in-process jobs: body mass x law on one ISO road.
const char* kSmall = R"([campaign]
name = "small"
command = "simulate"
out = "small.out"
[base]
road = "iso:C:60:2"
duration = 1.5
[factors]
passive.body_mass = [220.0, 260.0]
law = ["pa", "skyhook"]
)";

TEST(CampaignRun, EachJobsFiguresEqualQcarCompareLawsOnItsParameterFile) {
  const Scratch tmp("figures");
  const std::string& dir = tmp.path;
  spit(dir + "/small.toml", kSmall);
  const auto r = sh(qcar() + " campaign run " + dir + "/small.toml --jobs 2 --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto summary = json::parse(r.out);
  EXPECT_EQ(summary["jobs"], 4);
  EXPECT_EQ(summary["ok"], 4);
  EXPECT_EQ(summary["complete"], true);
  const std::string out = dir + "/small.out";
  std::map<std::string, double> aw;
  for (const char* id : {"job-0001", "job-0002", "job-0003", "job-0004"}) {
    const auto res = json::parse(slurp(out + "/jobs/" + id + ".json"));
    ASSERT_EQ(res["status"], "ok") << id;
    EXPECT_EQ(res["attempts"], 1);
    EXPECT_FALSE(res["provenance"]["qcar_version"].get<std::string>().empty());
    EXPECT_GT(res["provenance"]["wall_time_s"].get<double>(), 0.0);
    // The same case through the one-case command, in a process of its own.
    const std::string law = res["factors"]["law"];
    const auto cl = sh(qcar() + " compare-laws --law " + law + " --road iso:C:60:2 --duration 1.5 --params " + out +
                       "/params/" + id + ".toml --json");
    ASSERT_EQ(cl.status, 0) << cl.err;
    const auto l = json::parse(cl.out)["laws"][0];
    const auto& f = res["figures"];
    EXPECT_EQ(f["ab_rms"].get<double>(), l["ab_rms"].get<double>()) << id;
    EXPECT_EQ(f["aw_rms"].get<double>(), l["iso2631_wk"]["aw_rms"].get<double>()) << id;
    EXPECT_EQ(f["vdv"].get<double>(), l["iso2631_wk"]["vdv"].get<double>()) << id;
    EXPECT_EQ(f["travel_max"].get<double>(), l["susp_max_abs_m"].get<double>()) << id;
    EXPECT_EQ(f["tyre_load_rms"].get<double>(), l["tyre_load_rms_n"].get<double>()) << id;
    EXPECT_EQ(f["ua_max"].get<double>(), l["ua_max_abs_v"].get<double>()) << id;
    aw[id] = f["aw_rms"].get<double>();
  }
  // The factors reach the runs: mass and law both change the comfort figure.
  EXPECT_NE(aw["job-0001"], aw["job-0003"]);
  EXPECT_NE(aw["job-0001"], aw["job-0002"]);

  // results.csv: one row per job in id order, factors then figures.
  const std::string csv = slurp(out + "/results.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "job,status,passive.body_mass,law,ab_rms,aw_rms,aw_crest,vdv,travel_max,travel_rms,tyre_load_max,"
            "tyre_load_rms,tyre_load_ratio,ua_max");
  EXPECT_NE(csv.find("\njob-0003,ok,260,pa,"), std::string::npos);
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 5);

  // What `plan` prints for a job produces that job's result, elsewhere too.
  const auto plan = sh(qcar() + " campaign plan " + dir + "/small.toml --out " + dir + "/other.out");
  ASSERT_EQ(plan.status, 0) << plan.err;
  std::vector<std::string> lines;
  std::stringstream ss(plan.out);
  for (std::string l; std::getline(ss, l);) lines.push_back(l);
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_EQ(lines[2].substr(0, lines[2].find('\t', 9) + 1), "job-0003\tpassive.body_mass=260 law=pa\t");
  EXPECT_FALSE(fs::exists(dir + "/other.out")) << "plan writes nothing";
  const auto one = sh(lines[2].substr(lines[2].rfind('\t') + 1));
  ASSERT_EQ(one.status, 0) << one.err;
  EXPECT_EQ(json::parse(slurp(dir + "/other.out/jobs/job-0003.json"))["figures"],
            json::parse(slurp(out + "/jobs/job-0003.json"))["figures"]);
}

TEST(CampaignRun, CompareLawsJobsOfALatinHypercubeGiveEachLawsFigures) {
  const Scratch tmp("compare");
  const std::string& dir = tmp.path;
  spit(dir + "/c.toml", R"([campaign]
name = "cl"
command = "compare-laws"
design = "lhs"
samples = 6
seed = 9
figures = ["pa.aw_rms", "skyhook.aw_rms", "pa.travel_max", "skyhook.tyre_load_rms"]
[base]
laws = ["pa", "skyhook"]
road = "iso:D:80:1"
duration = 1.0
[factors]
passive.body_mass = { distribution = "uniform", min = 200.0, max = 280.0 }
)");
  const auto r = sh(qcar() + " campaign run " + dir + "/c.toml --quiet");
  ASSERT_EQ(r.status, 0) << r.err;
  std::set<int> strata;  // one sample in each sixth of [200, 280)
  for (int i = 1; i <= 6; ++i) {
    const auto res = json::parse(slurp(dir + "/cl.out/jobs/" + fmt_id(i) + ".json"));
    ASSERT_EQ(res["status"], "ok");
    strata.insert(static_cast<int>((res["factors"]["passive.body_mass"].get<double>() - 200) / 80 * 6));
    if (i != 4) continue;
    const auto cl = sh(qcar() + " compare-laws --law pa --law skyhook --road iso:D:80:1 --duration 1 --params " + dir +
                       "/cl.out/params/" + fmt_id(i) + ".toml --json");
    ASSERT_EQ(cl.status, 0) << cl.err;
    const auto laws = json::parse(cl.out)["laws"];
    EXPECT_EQ(res["figures"]["pa.aw_rms"].get<double>(), laws[0]["iso2631_wk"]["aw_rms"].get<double>());
    EXPECT_EQ(res["figures"]["skyhook.aw_rms"].get<double>(), laws[1]["iso2631_wk"]["aw_rms"].get<double>());
    EXPECT_EQ(res["figures"]["pa.travel_max"].get<double>(), laws[0]["susp_max_abs_m"].get<double>());
    EXPECT_EQ(res["figures"]["skyhook.tyre_load_rms"].get<double>(), laws[1]["tyre_load_rms_n"].get<double>());
  }
  EXPECT_EQ(strata.size(), 6u);
}

TEST(CampaignRun, ResumeAfterSigkillRunsOnlyTheMissingJobsAndGivesTheSameAggregate) {
  const Scratch tmp("resume");
  const std::string& dir = tmp.path;
  spit(dir + "/c.toml", R"([campaign]
name = "resume"
figures = ["aw_rms", "vdv", "travel_max", "tyre_load_rms"]
[base]
road = "iso:D:80:3"
duration = 3.0
[factors]
passive.body_mass = [200.0, 220.0, 240.0, 260.0, 280.0]
road.speed_kmh = [40.0, 70.0, 100.0, 130.0]
law = ["pa", "passive"]
)");
  // Uninterrupted.
  const auto a = sh(qcar() + " campaign run " + dir + "/c.toml --out " + dir + "/a --jobs 2 --batch 1 --quiet");
  ASSERT_EQ(a.status, 0) << a.err;
  ASSERT_EQ(result_count(dir + "/a"), 40u);

  // Killed with SIGKILL part way.
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const std::string exe = qcar(), file = dir + "/c.toml", out = dir + "/b";
    execl(exe.c_str(), exe.c_str(), "campaign", "run", file.c_str(), "--out", out.c_str(), "--jobs", "2", "--batch", "1",
          "--quiet", static_cast<char*>(nullptr));
    _exit(127);
  }
  const auto t0 = std::chrono::steady_clock::now();
  while (result_count(dir + "/b") < 8 && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60))
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  kill(pid, SIGKILL);
  int st = 0;
  waitpid(pid, &st, 0);
  ASSERT_TRUE(WIFSIGNALED(st));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the workers follow their parent (PR_SET_PDEATHSIG)
  const std::size_t kept = result_count(dir + "/b");
  ASSERT_GE(kept, 8u);
  ASSERT_LT(kept, 40u) << "the kill came too late to test a resume";
  EXPECT_FALSE(fs::exists(dir + "/b/results.csv"));
  for (const auto& e : fs::directory_iterator(dir + "/b/jobs")) {
    if (e.path().extension() != ".json") continue;
    EXPECT_NO_THROW(json::parse(slurp(e.path().string()))) << e.path();
  }

  const auto b = sh(qcar() + " campaign run " + dir + "/c.toml --out " + dir + "/b --jobs 2 --quiet --json");
  ASSERT_EQ(b.status, 0) << b.err;
  const auto s = json::parse(b.out);
  EXPECT_EQ(s["skipped"].get<std::size_t>(), kept);
  EXPECT_EQ(s["ran"].get<std::size_t>(), 40 - kept);
  const std::string csv = slurp(dir + "/b/results.csv");
  EXPECT_EQ(csv, slurp(dir + "/a/results.csv"));
  EXPECT_EQ(slurp(dir + "/b/report.html"), slurp(dir + "/a/report.html"));
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 41);

  // A run with everything done runs nothing.
  const auto again = sh(qcar() + " campaign run " + dir + "/c.toml --out " + dir + "/b --quiet --json");
  ASSERT_EQ(again.status, 0) << again.err;
  EXPECT_EQ(json::parse(again.out)["ran"], 0);
}

TEST(CampaignRun, AWorkerKilledMidJobIsRetriedAndTheCampaignCompletes) {
  const Scratch tmp("worker-kill");
  const std::string& dir = tmp.path;
  spit(dir + "/c.toml", R"([campaign]
name = "wk"
figures = ["aw_rms"]
[base]
road = "iso:C:60:1"
duration = 20.0
[factors]
passive.body_mass = [200.0, 220.0, 240.0, 260.0]
)");
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const std::string exe = qcar(), file = dir + "/c.toml";
    // One worker with all four jobs: the kill hits job-0002 and leaves job-0003 and job-0004 unbegun.
    execl(exe.c_str(), exe.c_str(), "campaign", "run", file.c_str(), "--jobs", "1", "--batch", "4", "--retries", "1",
          "--quiet", static_cast<char*>(nullptr));
    _exit(127);
  }
  // job-0002 has begun (its log exists) and has no result: kill its worker, the campaign's only child.
  const std::string out = dir + "/wk.out";
  const auto t0 = std::chrono::steady_clock::now();
  while (!fs::exists(out + "/logs/job-0002.log") && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60))
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  ASSERT_FALSE(fs::exists(out + "/jobs/job-0002.json")) << "job-0002 ended before the kill";
  const std::string children = slurp("/proc/" + std::to_string(pid) + "/task/" + std::to_string(pid) + "/children");
  ASSERT_FALSE(children.empty());
  const pid_t worker = std::stoi(children);
  ASSERT_EQ(kill(worker, SIGKILL), 0);
  int st = 0;
  waitpid(pid, &st, 0);
  ASSERT_TRUE(WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 0);
  const auto r = json::parse(slurp(out + "/jobs/job-0002.json"));
  EXPECT_EQ(r["status"], "ok");
  EXPECT_EQ(r["attempts"], 2);
  for (const char* id : {"job-0001", "job-0003", "job-0004"})  // done before, or not begun: one attempt each
    EXPECT_EQ(json::parse(slurp(out + "/jobs/" + id + ".json"))["attempts"], 1) << id;
  const std::string log = slurp(out + "/logs/job-0002.log");
  std::size_t headers = 0;
  for (std::size_t p = 0; (p = log.find("== job-0002", p)) != std::string::npos; ++p) ++headers;
  EXPECT_EQ(headers, 2u) << log;
  EXPECT_EQ(result_count(out), 4u);
}

TEST(CampaignRun, AFailingJobIsRetriedThenRecordedAsFailedWithItsLogTail) {
  const Scratch tmp("retry");
  const std::string& dir = tmp.path;
  // atol 1e-300 m: ARKODE gives up (ARK_TOO_MUCH_WORK) at the first step, every time.
  spit(dir + "/c.toml", R"([campaign]
name = "retry"
figures = ["aw_rms"]
[base]
road = "iso:C:60:1"
duration = 0.5
[factors]
simulation.atol_position = [1e-9, 1e-300]
)");
  const auto r = sh(qcar() + " campaign run " + dir + "/c.toml --retries 2 --json --quiet");
  EXPECT_EQ(r.status, 1) << r.err;
  const auto s = json::parse(r.out);
  EXPECT_EQ(s["ok"], 1);
  EXPECT_EQ(s["failed"], 1);
  const std::string out = dir + "/retry.out";
  const auto ok = json::parse(slurp(out + "/jobs/job-0001.json"));
  EXPECT_EQ(ok["status"], "ok");
  const auto bad = json::parse(slurp(out + "/jobs/job-0002.json"));
  EXPECT_EQ(bad["status"], "failed");
  EXPECT_EQ(bad["attempts"], 3);
  EXPECT_EQ(bad["exit_status"], 1);
  EXPECT_TRUE(bad["figures"]["aw_rms"].is_null());
  ASSERT_TRUE(bad["log_tail"].is_array());
  EXPECT_NE(bad["log_tail"].dump().find("ARK_TOO_MUCH_WORK"), std::string::npos) << bad.dump(2);
  const std::string log = slurp(out + "/logs/job-0002.log");
  std::size_t attempts = 0;
  for (std::size_t p = 0; (p = log.find("== job-0002", p)) != std::string::npos; ++p) ++attempts;
  EXPECT_EQ(attempts, 3u) << log;
  const std::string csv = slurp(out + "/results.csv");
  EXPECT_NE(csv.find("\njob-0002,failed,1e-300,\n"), std::string::npos) << csv;
  EXPECT_NE(slurp(out + "/report.html").find("id=\"failed-jobs\""), std::string::npos);
  const auto st = sh(qcar() + " campaign status " + dir + "/c.toml --json");
  ASSERT_EQ(st.status, 0) << st.err;
  EXPECT_EQ(json::parse(st.out)["failed_ids"], json::array({"job-0002"}));
}

TEST(CampaignRun, RunJobsOverDdsEqualInProcessSimulateJobs) {
  const Scratch tmp("dds");
  const std::string& dir = tmp.path;
  const std::string body = R"(
figures = ["ab_rms", "travel_max", "travel_rms"]
[base]
road = "iso:C:60:1"
duration = 1.0
[factors]
passive.body_mass = [220.0, 260.0]
)";
  spit(dir + "/run.toml", "[campaign]\nname = \"run\"\ncommand = \"run\"" + body);
  spit(dir + "/sim.toml", "[campaign]\nname = \"sim\"\ncommand = \"simulate\"" + body);
  // qcar run: road, plant and controller as DDS processes in lockstep, each job on a private domain.
  const auto r = sh(qcar() + " campaign run " + dir + "/run.toml --jobs 2 --quiet --json");
  ASSERT_EQ(r.status, 0) << r.err << slurp(dir + "/run.out/logs/job-0001.log");
  const auto s = sh(qcar() + " campaign run " + dir + "/sim.toml --jobs 2 --quiet");
  ASSERT_EQ(s.status, 0) << s.err;
  for (const char* id : {"job-0001", "job-0002"}) {
    const auto a = json::parse(slurp(dir + "/run.out/jobs/" + id + ".json"));
    const auto b = json::parse(slurp(dir + "/sim.out/jobs/" + id + ".json"));
    ASSERT_EQ(a["status"], "ok") << a.dump(2);
    EXPECT_NE(a["command"].get<std::string>().find(" run "), std::string::npos);
    EXPECT_EQ(a["figures"].dump(), b["figures"].dump()) << id;  // lockstep DDS = in-process, bit for bit
  }
  const auto heavy = json::parse(slurp(dir + "/run.out/jobs/job-0002.json"));
  const auto light = json::parse(slurp(dir + "/run.out/jobs/job-0001.json"));
  EXPECT_LT(heavy["figures"]["ab_rms"].get<double>(), light["figures"]["ab_rms"].get<double>());
}

TEST(CampaignRun, DiagnoseJobsFindFrictionOnlyInTheRecordingThatHasIt) {
  const Scratch tmp("diagnose");
  const std::string& dir = tmp.path;
  spit(dir + "/truth.toml", "[friction]\nmodel = \"stribeck\"\n");
  for (const auto& [name, truth] : {std::pair<std::string, std::string>{"clean", ""}, {"friction", " --truth " + dir + "/truth.toml"}}) {
    const auto g = sh(qcar() + " diagnose-generate --mode passive --duration 4 --out " + dir + "/" + name + ".csv" + truth);
    ASSERT_EQ(g.status, 0) << g.err;
  }
  spit(dir + "/c.toml", R"([campaign]
name = "diag"
command = "diagnose"
[base]
only = ["body_friction"]
[factors]
recording = ["clean.csv", "friction.csv"]
)");
  const auto r = sh(qcar() + " campaign run " + dir + "/c.toml --quiet");
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string csv = slurp(dir + "/diag.out/results.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "job,status,recording,verdict,causes,gain_pct,rms_over_noise_max");
  EXPECT_NE(csv.find("\njob-0001,ok,clean.csv,nothing_missing,none,"), std::string::npos) << csv;
  EXPECT_NE(csv.find("\njob-0002,ok,friction.csv,explained,body_friction,"), std::string::npos) << csv;
  const auto fric = json::parse(slurp(dir + "/diag.out/jobs/job-0002.json"));
  EXPECT_GT(fric["figures"]["gain_pct"].get<double>(), 50.0);
}

TEST(CampaignCli, BadCampaignExitsTwoNamingKeyAndLineAndWritesNothing) {
  const Scratch tmp("bad");
  const std::string& dir = tmp.path;
  spit(dir + "/c.toml", "[campaign]\nname = \"bad\"\n[factors]\npassive.body_mass = [200.0, 240.0]\npassive.bodymass = [1.0]\n");
  for (const char* sub : {"plan", "run"}) {
    const auto r = sh(qcar() + " campaign " + sub + " " + dir + "/c.toml");
    EXPECT_EQ(r.status, 2) << sub;
    EXPECT_NE(r.err.find(dir + "/c.toml:5: factors.passive.bodymass: unknown parameter key"), std::string::npos) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
  }
  EXPECT_FALSE(fs::exists(dir + "/bad.out"));
  const auto missing = sh(qcar() + " campaign plan " + dir + "/nope.toml");
  EXPECT_EQ(missing.status, 2);
  EXPECT_NE(missing.err.find("nope.toml: cannot read the campaign file"), std::string::npos) << missing.err;
}

TEST(CampaignReport, MonteCarloReportRendersInChromium) {
  const Scratch tmp("report");
  const std::string& dir = tmp.path;
  spit(dir + "/c.toml", R"([campaign]
name = "mc"
design = "monte-carlo"
samples = 12
seed = 5
figures = ["aw_rms", "travel_max"]
[base]
road = "iso:C:60:1"
duration = 1.0
[factors]
passive.body_mass = { distribution = "uniform", min = 200.0, max = 280.0 }
road.speed_kmh = { distribution = "normal", mean = 80.0, sd = 20.0, min = 30.0, max = 130.0 }
law = ["pa", "passive"]
)");
  const auto r = sh(qcar() + " campaign run " + dir + "/c.toml --quiet");
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string page = dir + "/mc.out/report.html";
  const std::string dom = report::test::chromium_dom(page);
  // 2 figures x 3 factors scatter plots, 2 histograms.
  EXPECT_EQ(report::test::attr(dom, dom.find("<body"), "data-rendered-plots"), "8");
  for (const char* id : {"fig-aw-rms-vs-passive-body-mass", "fig-travel-max-vs-road-speed-kmh", "fig-aw-rms-vs-law",
                         "hist-aw-rms", "hist-travel-max"}) {
    const auto svg = report::test::svg_by_id(dom, id);
    ASSERT_TRUE(svg.found) << id;
    ASSERT_FALSE(svg.series.empty()) << id;
    for (const auto& [name, s] : svg.series) EXPECT_TRUE(s.drawn) << id << " " << name;
  }
  // Points split by law: the two laws' jobs add up to the twelve.
  const auto by_mass = report::test::svg_by_id(dom, "fig-aw-rms-vs-passive-body-mass");
  ASSERT_TRUE(by_mass.series.count("law = pa") && by_mass.series.count("law = passive"));
  EXPECT_EQ(by_mass.series.at("law = pa").samples + by_mass.series.at("law = passive").samples, 12);
  EXPECT_NE(dom.find("id=\"sensitivity-src\""), std::string::npos);
  // PA against passive dominates the comfort figure: law ranks first for aw_rms.
  EXPECT_NE(dom.find(">law &gt; "), std::string::npos);
}

TEST(CampaignReport, TheExampleGridWritesItsTableAndReport) {
  const Scratch tmp("example");
  const std::string& dir = tmp.path;
  const auto r = sh(qcar() + " campaign run " QCAR_SOURCE_DIR "/examples/campaigns/mass-and-road.toml --out " + dir +
                    "/out --quiet --json");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(json::parse(r.out)["ok"], 54);
  const std::string csv = slurp(dir + "/out/results.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 55);
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "job,status,passive.body_mass,road.class,road.speed_kmh,mode,aw_rms,vdv,travel_max,travel_rms,tyre_load_rms,ua_max");
  // The passive rig has no valve: its ua_max is 0 in every row; the active rig's is not.
  std::stringstream ss(csv);
  std::string line;
  std::getline(ss, line);
  int passive = 0, active = 0;
  while (std::getline(ss, line)) {
    const std::string ua = line.substr(line.rfind(',') + 1);
    if (line.find(",passive,") != std::string::npos) {
      EXPECT_EQ(ua, "0") << line;
      ++passive;
    } else {
      EXPECT_NE(ua, "0") << line;
      ++active;
    }
  }
  EXPECT_EQ(passive, 27);
  EXPECT_EQ(active, 27);
  const std::string dom = report::test::chromium_dom(dir + "/out/report.html");
  // 6 figures x 4 factors; no histograms for a grid.
  EXPECT_EQ(report::test::attr(dom, dom.find("<body"), "data-rendered-plots"), "24");
  const auto by_class = report::test::svg_by_id(dom, "fig-aw-rms-vs-road-class");
  ASSERT_TRUE(by_class.found);
  for (const char* s : {"mode = active", "mode = passive", "mode = active: mean per level", "mode = passive: mean per level"}) {
    ASSERT_TRUE(by_class.series.count(s)) << s;
    EXPECT_TRUE(by_class.series.at(s).drawn) << s;
  }
  EXPECT_EQ(by_class.series.at("mode = active").samples, 27);
  EXPECT_EQ(by_class.series.at("mode = active: mean per level").samples, 3);
  EXPECT_NE(dom.find("id=\"sensitivity-main-effects\""), std::string::npos);
  EXPECT_EQ(dom.find("id=\"hist-"), std::string::npos);
  EXPECT_EQ(dom.find("id=\"failed-jobs\""), std::string::npos);
}

}  // namespace
}  // namespace qcar::campaign::test
