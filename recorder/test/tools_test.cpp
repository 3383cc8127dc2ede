// `qcar record info|cat|export|recover` on recordings written with qcar's
// own IDL and payloads serialized by Fast CDR.
#include "qcar/recorder/tools.h"
#include "qcar/recorder/export_steps.h"

#include <CLI/CLI.hpp>
#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>

#include "qcar/recorder/cli.h"
#include "qcar/recorder/mcap.h"

#include "qcar/test/support.h"

namespace qr = qcar::recorder;
namespace mc = qcar::recorder::mcap;
namespace fs = std::filesystem;

namespace {

using qcar::test::TempDir;

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

mc::Bytes encode(const std::function<void(eprosima::fastcdr::Cdr&)>& body) {
  std::vector<char> buf(1024);
  eprosima::fastcdr::FastBuffer fb(buf.data(), buf.size());
  eprosima::fastcdr::Cdr c(fb, eprosima::fastcdr::Cdr::LITTLE_ENDIANNESS, eprosima::fastcdr::Cdr::DDS_CDR);
  c.serialize_encapsulation();
  body(c);
  return {buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(c.getSerializedDataLength())};
}

double xb_of(std::uint64_t k) { return 0.01 * std::sin(0.01 * static_cast<double>(k)); }
double ua_of(std::uint64_t k) { return 0.5 * std::cos(0.02 * static_cast<double>(k)) + 1e-17 * static_cast<double>(k); }

struct Options {
  std::uint64_t n = 300;
  std::set<std::uint64_t> skip_state;  // seqs without a PlantState
  std::set<std::uint64_t> repeat;      // seqs whose measurement is sent twice (a lockstep re-send)
  bool second_rig = false;
  bool close = true;
};

// A 1 kHz recording: qcar/measurement, qcar/state, qcar/command, rig 1 (and 2).
void write_recording(const std::string& path, const Options& o) {
  const std::string idl = read_text(QCAR_IDL_FILE);
  const mc::ByteSpan idl_bytes(reinterpret_cast<const std::uint8_t*>(idl.data()), idl.size());
  mc::Writer w(path);
  const auto sm = w.add_schema("qcar::msg::Measurement", "omgidl", idl_bytes);
  const auto ss = w.add_schema("qcar::msg::PlantState", "omgidl", idl_bytes);
  const auto sc = w.add_schema("qcar::msg::ActuatorCommand", "omgidl", idl_bytes);
  const auto cm = w.add_channel(sm, "qcar/measurement", "cdr", {{"reliability", "RELIABLE"}});
  const auto cs = w.add_channel(ss, "qcar/state", "cdr", {{"reliability", "BEST_EFFORT"}});
  const auto cc = w.add_channel(sc, "qcar/command", "cdr", {});
  for (std::uint64_t k = 0; k < o.n; ++k) {
    for (std::uint64_t rig = 1; rig <= (o.second_rig ? 2u : 1u); ++rig) {
      const double t = 0.001 * static_cast<double>(k);
      const std::uint64_t ns = 1'000'000ull * k + rig;
      const auto meas = encode([&](eprosima::fastcdr::Cdr& c) {
        c << rig << k << t << 0.02 * t << xb_of(k) * static_cast<double>(rig) << -xb_of(k) << 0.0 << 0.0 << 100.0 * t
          << 1e7 << 2e7 << 3.0 << 1e-4;
      });
      w.write(mc::MessageView{cm, static_cast<std::uint32_t>(k), ns, ns, meas});
      if (o.repeat.count(k)) w.write(mc::MessageView{cm, static_cast<std::uint32_t>(k), ns + 50, ns + 50, meas});
      const auto cmd = encode([&](eprosima::fastcdr::Cdr& c) {
        c << rig << k << t << -ua_of(k) << std::uint64_t{1234} << std::int64_t{10} << std::int64_t{0};
      });
      w.write(mc::MessageView{cc, static_cast<std::uint32_t>(k), ns + 100, ns + 100, cmd});
      if (!o.skip_state.count(k)) {
        const auto st = encode([&](eprosima::fastcdr::Cdr& c) {
          c << rig << k << t;
          for (int i = 0; i < 13; ++i) c << 0.5;
          c << ua_of(k) << std::uint64_t{0} << k << std::uint64_t{1234};
        });
        w.write(mc::MessageView{cs, static_cast<std::uint32_t>(k), ns + 200, ns + 200, st});
      }
    }
  }
  w.add_metadata("qcar.losses", {{"qcar/measurement", "0"}, {"qcar/state", "0"}});
  if (o.close) {
    w.close();
  } else {
    w.flush();
    // Leave the file without DataEnd/summary/footer, as a killed recorder does.
    const auto b = mc::load_file(path);
    w.close();
    std::ofstream(path, std::ios::binary | std::ios::trunc)
        .write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size() - 3));
  }
}

}  // namespace

TEST(RecordTools, ExportGivesAValidMeasuredFileWithStateUa) {
  TempDir d;
  const auto rec = d.file("run.mcap");
  write_recording(rec, {});
  const auto csv = d.file("run.csv");
  std::ostringstream log;
  qr::record_export(rec, csv, {}, log);
  const auto m = qr::read_measured_csv(csv, std::string("active"));
  EXPECT_EQ(m.rows(), 300u);
  EXPECT_EQ(*m.mode, "active");
  EXPECT_EQ(m.input_hold, qr::InputHold::Zoh);
  EXPECT_EQ(m.columns, (std::vector<std::string>{"t", "xr", "xb", "xw", "ua", "fhyd", "p1", "p2", "ab", "xs"}));
  for (std::uint64_t k = 0; k < 300; ++k) {
    ASSERT_EQ(m.col("t")[k], 0.001 * static_cast<double>(k));
    ASSERT_EQ(m.col("xb")[k], xb_of(k));  // bit-exact through CDR, MCAP and CSV
    // auto: the command qcar/state k names as applied (cmd_seq k, controller 1234), not the state's own field
    ASSERT_EQ(m.col("ua")[k], -ua_of(k));
  }
  EXPECT_NEAR(m.step(), 1e-3, 1e-12);
  EXPECT_NE(m.metadata.at("ua_source").find("qcar/command"), std::string::npos);
  EXPECT_NE(m.metadata.at("ua_source").find("qcar/state"), std::string::npos);

  // ua from the state's field, or from the commands by seq.
  qr::ExportOptions o;
  o.ua_from = "state";
  const auto ms = qr::export_measured(rec, o, log);
  EXPECT_EQ(ms.col("ua")[17], ua_of(17));
  o.ua_from = "command";
  const auto mc2 = qr::export_measured(rec, o, log);
  EXPECT_EQ(mc2.col("ua")[17], -ua_of(17));
  // Passive export.
  o.ua_from = "none";
  const auto mp = qr::export_measured(rec, o, log);
  EXPECT_EQ(*mp.mode, "passive");
  EXPECT_FALSE(mp.has("ua"));
}

// A measurement sent again (same seq) is the same period,
// not a second row (it used to fail: "time not strictly increasing").
TEST(RecordTools, ExportKeepsOneRowPerPeriod) {
  TempDir d;
  const auto rec = d.file("rep.mcap");
  Options o;
  o.repeat = {0, 7, 150};
  write_recording(rec, o);
  std::ostringstream log;
  const auto m = qr::export_measured(rec, {}, log);
  ASSERT_EQ(m.rows(), 300u);
  for (std::uint64_t k = 0; k < 300; ++k) ASSERT_EQ(m.col("t")[k], 0.001 * static_cast<double>(k));
  EXPECT_NE(log.str().find("3 repeated sample(s)"), std::string::npos) << log.str();
}

TEST(RecordTools, ExportRefusesAGappedResultAndWritesNothing) {
  TempDir d;
  const auto rec = d.file("gap.mcap");
  Options o;
  o.skip_state = {150};
  write_recording(rec, o);
  const auto csv = d.file("gap.csv");
  std::ostringstream log;
  try {
    qr::record_export(rec, csv, {}, log);
    ADD_FAILURE() << "exported a file with a time gap";
  } catch (const qr::FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("median step"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(csv));
  EXPECT_NE(log.str().find("1 of 300"), std::string::npos) << log.str();
}

TEST(RecordTools, ExportNeedsARigChoiceWhenSeveralWereRecorded) {
  TempDir d;
  const auto rec = d.file("two.mcap");
  Options o;
  o.second_rig = true;
  write_recording(rec, o);
  std::ostringstream log;
  try {
    qr::export_measured(rec, {}, log);
    ADD_FAILURE();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("--rig"), std::string::npos) << e.what();
  }
  qr::ExportOptions r2;
  r2.rig = 2;
  const auto m = qr::export_measured(rec, r2, log);
  EXPECT_EQ(m.rows(), 300u);
  EXPECT_EQ(m.col("xb")[40], 2.0 * xb_of(40));
  r2.rig = 5;
  EXPECT_THROW(qr::export_measured(rec, r2, log), std::runtime_error);
}

// The steps of export_measured one at a time: the source topic, the rows of
// the chosen rig with the re-sent seq left out, then ua from the command the
// state names as applied.
TEST(RecordTools, ExportStepsPickTheRigDedupAndAttachTheAppliedUa) {
  namespace es = qr::export_steps;
  TempDir d;
  const auto rec = d.file("steps.mcap");
  Options o;
  o.second_rig = true;
  o.repeat = {7};
  write_recording(rec, o);
  std::ostringstream log;
  const es::Recording r = es::load_recording(rec, log);
  qr::ExportOptions opt;
  const auto& src = es::pick_source(r, opt);
  EXPECT_EQ(src.topic, "qcar/measurement");
  EXPECT_EQ(r.type_of(src), "Measurement");
  EXPECT_THROW(es::source_rows(r, src, opt, log), std::runtime_error);  // two rigs, none chosen
  opt.rig = 2;
  auto rows = es::source_rows(r, src, opt, log);
  ASSERT_EQ(rows.rows.size(), 300u);  // 301 sent: seq 7 twice
  EXPECT_NE(log.str().find("1 repeated sample(s)"), std::string::npos) << log.str();
  EXPECT_EQ(rows.rows[40].v.at("xb"), 2.0 * xb_of(40));
  EXPECT_EQ(rows.rows[40].v.count("ua"), 0u);
  const std::string how = es::attach_ua(r, src, opt, rows, log);
  EXPECT_NE(how.find("cmd_seq"), std::string::npos) << how;
  // The command's ua, not the state's own field (+ua_of).
  EXPECT_EQ(rows.rows[40].v.at("ua"), -ua_of(40));
  EXPECT_FALSE(es::attach_road_slope(r, rows));  // no road topic
  const auto m = es::measured_table(r, src, rows.rows, how, false);
  EXPECT_EQ(m.mode, "active");
  EXPECT_EQ(m.columns.front(), "t");
}

TEST(RecordTools, InfoAndCatDescribeAndDecode) {
  TempDir d;
  const auto rec = d.file("info.mcap");
  write_recording(rec, {});
  std::ostringstream text;
  qr::record_info(rec, text);
  EXPECT_NE(text.str().find("status:    complete"), std::string::npos) << text.str();
  EXPECT_NE(text.str().find("qcar/measurement  type qcar::msg::Measurement"), std::string::npos) << text.str();
  EXPECT_NE(text.str().find("qcar.losses"), std::string::npos);
  std::ostringstream js;
  qr::record_info(rec, js, true);
  const auto j = nlohmann::json::parse(js.str());
  EXPECT_EQ(j["messages"].get<int>(), 900);
  EXPECT_EQ(j["channels"].size(), 3u);
  EXPECT_EQ(j["channels"][0]["messages"].get<int>(), 300);
  EXPECT_NEAR(j["channels"][0]["rate_hz"].get<double>(), 1000.0, 1e-6);
  EXPECT_EQ(j["channels"][0]["metadata"]["reliability"], "RELIABLE");

  std::ostringstream cat;
  qr::record_cat(rec, cat, {"qcar/command"}, 3);
  std::istringstream lines(cat.str());
  std::string line;
  int n = 0;
  while (std::getline(lines, line)) {
    const auto m = nlohmann::json::parse(line);
    EXPECT_EQ(m["topic"], "qcar/command");
    EXPECT_EQ(m["data"]["seq"].get<int>(), n);
    EXPECT_EQ(m["data"]["ua"].get<double>(), -ua_of(static_cast<std::uint64_t>(n)));
    EXPECT_EQ(m["data"]["controller"].get<int>(), 1234);
    ++n;
  }
  EXPECT_EQ(n, 3);
  std::ostringstream none;
  EXPECT_THROW(qr::record_cat(rec, none, {"no/such/topic"}), std::runtime_error);
  EXPECT_TRUE(none.str().empty());
}

TEST(RecordTools, TruncatedRecordingIsReportedExportedAndRecovered) {
  TempDir d;
  const auto rec = d.file("cut.mcap");
  Options o;
  o.close = false;
  write_recording(rec, o);
  std::ostringstream text;
  qr::record_info(rec, text);
  EXPECT_NE(text.str().find("TRUNCATED"), std::string::npos) << text.str();
  std::ostringstream log;
  const auto m = qr::export_measured(rec, {}, log);
  EXPECT_EQ(m.rows(), 300u);  // every chunk was complete
  EXPECT_NE(log.str().find("note"), std::string::npos);

  // Through the CLI, as `qcar record recover FILE --out OUT` and `qcar record info OUT --json`.
  const auto out = d.file("fixed.mcap");
  {
    CLI::App app;
    qr::add_record_command(app);
    app.parse("record recover --out " + out + " " + rec, false);
  }
  EXPECT_TRUE(mc::has_valid_summary(mc::load_file(out)));
  {
    CLI::App app;
    qr::add_record_command(app);
    std::stringstream captured;
    auto* old = std::cout.rdbuf(captured.rdbuf());
    try {
      app.parse("record info --json " + out, false);
    } catch (...) {
      std::cout.rdbuf(old);
      throw;
    }
    std::cout.rdbuf(old);
    const auto j = nlohmann::json::parse(captured.str());
    EXPECT_TRUE(j["complete"].get<bool>());
    EXPECT_EQ(j["messages"].get<int>(), 900);
  }
}

TEST(RecordTools, CorruptOrMissingFilesGiveClearErrors) {
  TempDir d;
  const auto bad = d.file("bad.mcap");
  std::ofstream(bad) << "not an mcap file at all";
  std::ostringstream out;
  try {
    qr::record_info(bad, out);
    ADD_FAILURE();
  } catch (const mc::McapError& e) {
    EXPECT_NE(std::string(e.what()).find("offset 0"), std::string::npos) << e.what();
  }
  EXPECT_THROW(qr::record_info(d.file("missing.mcap"), out), std::runtime_error);
  std::ostringstream log;
  EXPECT_THROW(qr::record_export(bad, d.file("x.csv"), {}, log), std::runtime_error);
  EXPECT_FALSE(fs::exists(d.file("x.csv")));
  EXPECT_TRUE(out.str().empty());
}
