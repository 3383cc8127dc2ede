// qcar-live against the field's own clients, during real lockstep runs:
//
//  * @foxglove/ws-protocol's FoxgloveClient (live_client.mjs) subscribes to
//    every channel before a 15 s run starts and decodes every message with
//    @foxglove/omgidl-serialization from the advertised schema; the
//    measurements and commands it got equal the run's signals.csv period by
//    period, bit for bit, and it got every period unless qcar-live reported
//    drops or losses (then no more are missing than reported);
//  * headless Chromium loads the live page that `qcar run --live PORT`
//    serves (page_check.mjs, over the DevTools protocol); the values it
//    plots advance during the run and equal the run's signals at their
//    period index k.
#include <csignal>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <regex>
#include <set>
#include <thread>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "live_support.h"
#include "qcar/idl/dds.h"
#include "qcar/recorder/measured_csv.h"
#include "qcar/test/support.h"

namespace {

namespace qi = qcar::idl;
using namespace qcar::test;
using namespace qcar::live::test;
using namespace std::chrono_literals;
using nlohmann::json;

/// "a=1 b=2" parts of a status message after `label` (up to " | " or the end).
std::map<std::string, std::uint64_t> counts_after(const std::string& msg, const std::string& label) {
  std::map<std::string, std::uint64_t> m;
  const auto at = msg.find(label);
  if (at == std::string::npos) return m;
  auto part = msg.substr(at + label.size());
  part = part.substr(0, part.find(" | "));
  static const std::regex kv(R"(([\w/]+)=(\d+))");
  for (std::sregex_iterator it(part.begin(), part.end(), kv), end; it != end; ++it)
    m[(*it)[1]] = std::stoull((*it)[2]);
  return m;
}

TEST(LiveInterop, FoxgloveClientDecodesEveryPeriodOfALockstepRunAsTheSignals) {
  TempDir dir("qcar_live_interop_");
  const int domain = qi::private_domain(51);
  qi::Process live(bin("qcar-live"), common(domain) + std::vector<std::string>{"--port", "0"}, dir / "live.log");
  const auto line = wait_line(dir / "live.log", "qcar-live: ready:", live, 30s);
  ASSERT_TRUE(line) << slurp(dir / "live.log");
  const auto port = ready_port(*line);
  qi::Process client(QCAR_NODE,
                     {QCAR_LIVE_CLIENT, "--url", fmt::format("ws://127.0.0.1:{}", port), "--ready", dir / "ready",
                      "--out", dir / "client.json", "--timeout", "180"},
                     dir / "client.log");
  ASSERT_TRUE(qi::wait_until([&] { return std::filesystem::exists(dir / "ready") || !client.running(); }, 30s));
  ASSERT_TRUE(std::filesystem::exists(dir / "ready")) << slurp(dir / "client.log");
  std::this_thread::sleep_for(300ms);  // the subscribe is handled
  const auto t0 = std::chrono::steady_clock::now();
  qi::Process run(bin("qcar"),
                  {"run", "--domain", std::to_string(domain), "--duration", "15", "--out", dir / "run", "--quiet"},
                  dir / "run.log");
  ASSERT_EQ(wait_ok(run, 150s), 0) << slurp(dir / "run.log");
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::this_thread::sleep_for(500ms);
  live.signal(SIGTERM);  // the final status, then the close: the client writes what it got
  EXPECT_EQ(wait_ok(live, 15s), 130) << slurp(dir / "live.log");
  ASSERT_EQ(wait_ok(client, 30s), 0) << slurp(dir / "client.log");
  const auto got = json::parse(slurp(dir / "client.json"));

  // The protocol as the field's client sees it.
  EXPECT_EQ(got["server"]["capabilities"], json::array({"time"}));
  ASSERT_EQ(got["channels"].size(), 6u);
  for (const auto& c : got["channels"]) {
    EXPECT_EQ(c["encoding"], "cdr");
    EXPECT_EQ(c["schemaEncoding"], "omgidl");
  }
  EXPECT_GT(got["time_frames"].get<int>(), 10);
  EXPECT_TRUE(got["time_monotonic"].get<bool>());
  EXPECT_EQ(got["close_code"], 1001) << got["close_reason"];
  // Every topic's messages decoded (the script exits 1 on any that does not).
  for (const char* t : {"qcar/road", "qcar/measurement", "qcar/command", "qcar/state", "qcar/status", "qcar/progress"})
    EXPECT_GT(got["counts"][t].get<int>(), 0) << t;
  // What qcar-live says it dropped for this client and lost before it.
  std::map<std::string, std::uint64_t> dropped, lost, unmatched;
  bool final_seen = false;
  for (const auto& s : got["statuses"]) {
    const auto msg = s["message"].get<std::string>();
    for (const auto& [k, v] : counts_after(msg, "dropped: ")) dropped[k] = std::max(dropped[k], v);
    for (const auto& [k, v] : counts_after(msg, "(DDS): ")) lost[k] = std::max(lost[k], v);
    for (const auto& [k, v] : counts_after(msg, "matched the writer: ")) unmatched[k] = std::max(unmatched[k], v);
    if (s["id"] == "qcar-live.final") final_seen = true;
  }
  EXPECT_TRUE(final_seen);

  const auto d = qcar::recorder::read_measured_csv(dir / "run/signals.csv");
  const std::size_t rows = d.rows();
  ASSERT_GT(rows, 15000u);
  const auto& t = d.col("t");
  const auto& xr = d.col("xr");
  const auto& xb = d.col("xb");
  const auto& xw = d.col("xw");
  const auto& ab = d.col("ab");
  const auto& ua = d.col("ua");
  const auto& fhyd = d.col("fhyd");
  std::set<std::uint64_t> meas_k, cmd_k;
  std::size_t differ = 0;
  for (const auto& m : got["measurements"]) {
    const auto k = m[0].get<std::uint64_t>();
    ASSERT_LT(k, rows);
    meas_k.insert(k);
    // Bit for bit: the CDR bytes decoded by the field's reader are the plant's doubles.
    const double want[] = {t[k], xr[k], xb[k], xw[k], ab[k]};
    for (int i = 0; i < 5; ++i)
      if (m[1 + i].get<double>() != want[i] && differ++ < 5)
        ADD_FAILURE() << "measurement k=" << k << " field " << i << ": " << m[1 + i] << " vs " << want[i];
    if (m[8].get<double>() != fhyd[k] && differ++ < 5) ADD_FAILURE() << "fhyd k=" << k;
  }
  for (const auto& c : got["commands"]) {
    const auto k = c[0].get<std::uint64_t>();
    ASSERT_LT(k, rows);
    cmd_k.insert(k);
    if (c[2].get<double>() != ua[k] && differ++ < 5)
      ADD_FAILURE() << "command k=" << k << ": ua " << c[2] << " vs signals " << ua[k];
  }
  EXPECT_EQ(differ, 0u);
  const auto missing_meas = rows - meas_k.size(), missing_cmd = rows - cmd_k.size();
  const auto first_missing = [&](const std::set<std::uint64_t>& ks) {
    std::string s;
    for (std::size_t k = 0, n = 0; k < rows && n < 5; ++k)
      if (!ks.count(k)) s += (n++ ? ", " : "k = ") + std::to_string(k);
    return s;
  };
  SCOPED_TRACE("missing measurements: " + first_missing(meas_k) + "; missing commands: " + first_missing(cmd_k));
  const auto told_meas = dropped["qcar/measurement"] + lost["qcar/measurement"] + unmatched["qcar/measurement"];
  const auto told_cmd = dropped["qcar/command"] + lost["qcar/command"] + unmatched["qcar/command"];
  if (told_meas == 0) EXPECT_EQ(missing_meas, 0u) << "it kept up (nothing reported dropped) but periods are missing";
  else EXPECT_LE(missing_meas, told_meas);
  if (told_cmd == 0) EXPECT_EQ(missing_cmd, 0u) << "it kept up (nothing reported dropped) but commands are missing";
  else EXPECT_LE(missing_cmd, told_cmd);
  const double rate = got["rate_per_s"].get<double>();
  RecordProperty("messages", got["messages"].get<int>());
  RecordProperty("rate_per_s", static_cast<int>(rate));
  std::printf("Foxglove client: %d messages in a %.1f s lockstep run (%.0f messages/s), %zu of %zu periods' "
              "measurements, %zu commands; qcar-live told of %llu measurements and %llu commands it did not send (dropped, "
              "lost, or written before it matched the writer)\n",
              got["messages"].get<int>(), wall, rate, meas_k.size(), rows, cmd_k.size(),
              static_cast<unsigned long long>(told_meas), static_cast<unsigned long long>(told_cmd));
}

TEST(LiveInterop, LivePageInChromiumPlotsTheRunAsItGoes) {
  TempDir dir("qcar_live_interop_");
  const auto port = free_port();
  qi::Process run(bin("qcar"),
                  {"run", "--live", std::to_string(port), "--duration", "15", "--out", dir / "run", "--quiet"},
                  dir / "run.log");
  ASSERT_TRUE(wait_line(dir / "run.log", "qcar run: live view at", run, 60s)) << slurp(dir / "run.log");
  qi::Process page(QCAR_NODE,
                   {QCAR_PAGE_CHECK, "--chromium", QCAR_CHROMIUM, "--url", fmt::format("http://127.0.0.1:{}/", port),
                    "--out", dir / "page.json", "--timeout", "120", "--screenshot", dir / "page.png"},
                   dir / "page.log");
  ASSERT_EQ(wait_ok(run, 150s), 0) << slurp(dir / "run.log");
  ASSERT_EQ(wait_ok(page, 60s), 0) << slurp(dir / "page.log");
  const auto got = json::parse(slurp(dir / "page.json"));
  const auto& snaps = got["snapshots"];
  // It advanced: the newest period shown grew over at least three snapshots while connected.
  std::int64_t prev = -1;
  int advances = 0;
  for (const auto& s : snaps)
    if (s["connected"].get<bool>() && !s["last_seq"].is_null()) {
      const auto k = s["last_seq"].get<std::int64_t>();
      if (k > prev && prev >= 0) ++advances;
      prev = k;
    }
  EXPECT_GE(advances, 3) << snaps.dump();
  const auto& last = snaps.back();
  EXPECT_EQ(last["data"]["driver"], "1");     // qcar run's controller 1 drove
  EXPECT_EQ(last["data"]["fallback"], "0");
  const auto summary = json::parse(slurp(dir / "run/summary.json"));
  const auto misses = summary["plant"]["late_commands"].get<int>() + summary["plant"]["missing_commands"].get<int>();
  EXPECT_EQ(last["data"]["misses"], std::to_string(misses));
  EXPECT_EQ(last["dropped"].get<int>(), 0);
  for (const auto& n : last["drawn"]) EXPECT_GT(n.get<int>(), 100) << "a plot drew almost nothing";

  // Every plotted point is the run's value at its period k (mm for the displacements).
  const auto d = qcar::recorder::read_measured_csv(dir / "run/signals.csv");
  const auto& series = got["final"];
  ASSERT_TRUE(series.is_object()) << got.dump().substr(0, 2000);
  const struct {
    const char* name;
    const char* col;
    double scale;
  } checks[] = {{"xr road", "xr", 1e3}, {"xb body", "xb", 1e3}, {"xw wheel", "xw", 1e3}, {"ua controller 1", "ua", 1}};
  for (const auto& c : checks) {
    SCOPED_TRACE(c.name);
    ASSERT_TRUE(series.contains(c.name)) << series.dump().substr(0, 500);
    const auto& pts = series[c.name]["points"];
    EXPECT_GT(pts.size(), 500u);  // 10 s of rig time at one point per 5 ms, about 2000
    const auto& col = d.col(c.col);
    std::size_t bad = 0;
    for (const auto& p : pts) {
      const auto k = p["k"].get<std::size_t>();
      ASSERT_LT(k, d.rows());
      const double want = col[k] * c.scale;
      if (std::abs(p["v"].get<double>() - want) > 1e-12 * std::max(1.0, std::abs(want)) && bad++ < 3)
        ADD_FAILURE() << "k=" << k << ": plotted " << p["v"] << ", the run " << want;
      EXPECT_DOUBLE_EQ(p["t"].get<double>(), d.col("t")[k]);
    }
  }
  const auto& rtt = series["round trip, controller 1"]["points"];
  ASSERT_GT(rtt.size(), 500u);
  for (const auto& p : rtt) {
    EXPECT_GT(p["v"].get<double>(), 0.0);
    EXPECT_LT(p["v"].get<double>(), 1000.0);  // [ms]
  }
}

}  // namespace
