// Tests of the measured-data CSV reader/writer (docs/measured-data-format.md).
#include "qcar/recorder/measured_csv.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

namespace qr = qcar::recorder;
namespace fs = std::filesystem;

namespace {

// A valid file: metadata, header, n rows at step h; `row_hook` may rewrite a row.
struct Gen {
  std::string meta = "# format: qcar-measured/1\n# mode: active\n# sample_rate_hz: 1000\n";
  std::string header = "t,xr,xb,xw,ua";
  std::size_t rows = 150;
  double h = 1e-3;
  std::string eol = "\n";
  std::function<std::string(std::size_t, const std::string&)> row_hook;

  std::string text() const {
    std::ostringstream s;
    s.precision(17);
    s << meta << header << eol;
    for (std::size_t i = 0; i < rows; ++i) {
      std::ostringstream r;
      r.precision(17);
      const double t = static_cast<double>(i) * h;
      r << t << ',' << 0.05 * std::sin(t) << ',' << 0.01 * t << ',' << -0.002 * t << ',' << 0.5;
      std::string line = r.str();
      if (row_hook) line = row_hook(i, line);
      s << line << eol;
    }
    return s.str();
  }
};

// Line number of data row i (1-based lines): metadata lines + header + i + 1.
std::size_t line_of_row(const Gen& g, std::size_t i) {
  const auto meta_lines = static_cast<std::size_t>(std::count(g.meta.begin(), g.meta.end(), '\n'));
  return meta_lines + 1 + i + 1;
}

// Expects a FormatError whose message contains every fragment.
void expect_refused(const std::string& text, std::vector<std::string> fragments,
                    const std::optional<std::string>& mode = {}) {
  try {
    qr::parse_measured_csv(text, "test.csv", mode);
    ADD_FAILURE() << "accepted a bad file; expected: " << fragments.front();
  } catch (const qr::FormatError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("test.csv"), std::string::npos) << msg;
    for (const auto& f : fragments) EXPECT_NE(msg.find(f), std::string::npos) << "'" << f << "' not in: " << msg;
  }
}

std::string replace_field(const std::string& row, std::size_t k, const std::string& v) {
  std::vector<std::string> f;
  std::stringstream ss(row);
  std::string x;
  while (std::getline(ss, x, ',')) f.push_back(x);
  f.at(k) = v;
  std::string out;
  for (std::size_t i = 0; i < f.size(); ++i) out += (i ? "," : "") + f[i];
  return out;
}

}  // namespace

TEST(MeasuredCsv, ReadsValidFileWithMetadata) {
  Gen g;
  g.meta += "# source: rig 3\n# custom_key: kept value\n# input_hold: zoh\n";
  const auto d = qr::parse_measured_csv(g.text(), "test.csv");
  EXPECT_EQ(d.rows(), 150u);
  ASSERT_TRUE(d.mode.has_value());
  EXPECT_EQ(*d.mode, "active");
  EXPECT_EQ(d.input_hold, qr::InputHold::Zoh);
  EXPECT_EQ(d.metadata.at("custom_key"), "kept value");
  EXPECT_EQ(d.metadata.at("source"), "rig 3");
  EXPECT_EQ(d.columns, (std::vector<std::string>{"t", "xr", "xb", "xw", "ua"}));
  EXPECT_NEAR(d.step(), 1e-3, 1e-15);
  EXPECT_DOUBLE_EQ(d.col("ua")[7], 0.5);
  EXPECT_THROW(d.col("p1"), qr::FormatError);
}

TEST(MeasuredCsv, AcceptsCrLfAnyColumnOrderAndDefaults) {
  Gen g;
  g.meta = "";  // no metadata at all: passive not required, smooth default
  g.header = "xw,t,xb,xr,ua";
  g.eol = "\r\n";
  const auto d = qr::parse_measured_csv(g.text(), "test.csv");
  EXPECT_FALSE(d.mode.has_value());
  EXPECT_EQ(d.input_hold, qr::InputHold::Smooth);
  EXPECT_EQ(d.columns.front(), "xw");
  // With header "xw,t,..." the generator's first field (t) lands in xw.
  EXPECT_NEAR(d.col("xw")[10], 10 * 1e-3, 1e-15);
  EXPECT_EQ(d.rows(), 150u);
}

TEST(MeasuredCsv, RefusesEmptyFile) {
  expect_refused("", {"line 1", "empty"});
  expect_refused("\n\n", {"line 1", "empty"});
}

TEST(MeasuredCsv, RefusesMissingRequiredColumn) {
  Gen g;
  g.header = "t,xr,xw,ua,xb2";
  expect_refused(g.text(), {"line 4", "column 'xb'", "missing required column"});
}

TEST(MeasuredCsv, RefusesMissingUaWhenFileModeActive) {
  Gen g;
  g.header = "t,xr,xb,xw,fhyd";
  expect_refused(g.text(), {"line 4", "column 'ua'", "mode: active", "line 2"});
}

TEST(MeasuredCsv, RefusesMissingUaWhenCallerModeActive) {
  Gen g;
  g.meta = "# format: qcar-measured/1\n# mode: passive\n";
  g.header = "t,xr,xb,xw,fhyd";
  // Passive reading is fine ...
  EXPECT_NO_THROW(qr::parse_measured_csv(g.text(), "test.csv", std::string("passive")));
  // ... an active reading of the same file is refused.
  expect_refused(g.text(), {"line 3", "column 'ua'", "requested active mode"}, std::string("active"));
}

TEST(MeasuredCsv, RefusesNonNumericValue) {
  Gen g;
  g.row_hook = [](std::size_t i, const std::string& r) { return i == 42 ? replace_field(r, 2, "abc") : r; };
  expect_refused(g.text(), {"line " + std::to_string(line_of_row(g, 42)), "column 'xb'", "non-numeric", "abc"});
  g.row_hook = [](std::size_t i, const std::string& r) { return i == 5 ? replace_field(r, 1, "1.0.0") : r; };
  expect_refused(g.text(), {"line " + std::to_string(line_of_row(g, 5)), "column 'xr'", "non-numeric"});
  g.row_hook = [](std::size_t i, const std::string& r) { return i == 6 ? replace_field(r, 3, "") : r; };
  expect_refused(g.text(), {"line " + std::to_string(line_of_row(g, 6)), "column 'xw'", "non-numeric"});
}

TEST(MeasuredCsv, RefusesNonFiniteValues) {
  for (const std::string bad : {"nan", "NaN", "inf", "-inf", "1e400"}) {
    Gen g;
    g.row_hook = [&](std::size_t i, const std::string& r) { return i == 77 ? replace_field(r, 4, bad) : r; };
    try {
      qr::parse_measured_csv(g.text(), "test.csv");
      ADD_FAILURE() << "accepted " << bad;
    } catch (const qr::FormatError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find("line " + std::to_string(line_of_row(g, 77))), std::string::npos) << msg;
      EXPECT_NE(msg.find("column 'ua'"), std::string::npos) << msg;
    }
  }
}

TEST(MeasuredCsv, RefusesTimeNotStrictlyIncreasing) {
  Gen g;
  g.row_hook = [&](std::size_t i, const std::string& r) {
    return (i == 59 || i == 60) ? replace_field(r, 0, "0.059") : r;  // two equal times
  };
  expect_refused(g.text(), {"line " + std::to_string(line_of_row(g, 60)), "column 't'", "not strictly increasing"});
  g.row_hook = [&](std::size_t i, const std::string& r) { return i == 60 ? replace_field(r, 0, "0.01") : r; };
  expect_refused(g.text(), {"line " + std::to_string(line_of_row(g, 60)), "column 't'", "not strictly increasing"});
}

TEST(MeasuredCsv, RefusesNonUniformStep) {
  Gen g;
  // Row 100 shifted by 2 % of the step: both neighbouring steps vary by 2 %.
  g.row_hook = [&](std::size_t i, const std::string& r) {
    return i == 100 ? replace_field(r, 0, "0.10002") : r;
  };
  expect_refused(g.text(), {"line " + std::to_string(line_of_row(g, 100)), "column 't'", "median step"});
  // A 0.5 % jitter is accepted.
  g.row_hook = [&](std::size_t i, const std::string& r) {
    return i == 100 ? replace_field(r, 0, "0.100005") : r;
  };
  EXPECT_NO_THROW(qr::parse_measured_csv(g.text(), "test.csv"));
}

TEST(MeasuredCsv, RefusesSampleRateDisagreeingWithStep) {
  Gen g;
  g.meta = "# format: qcar-measured/1\n# mode: active\n# sample_rate_hz: 500\n";
  expect_refused(g.text(), {"line 3", "column 't'", "sample_rate_hz"});
}

TEST(MeasuredCsv, RefusesTooFewRows) {
  Gen g;
  g.rows = 99;
  expect_refused(g.text(), {"line " + std::to_string(line_of_row(g, 98)), "99 data rows", "100"});
  g.rows = 100;
  EXPECT_NO_THROW(qr::parse_measured_csv(g.text(), "test.csv"));
}

TEST(MeasuredCsv, RefusesUnknownFormatVersion) {
  Gen g;
  g.meta = "# source: x\n# format: qcar-measured/2\n";
  expect_refused(g.text(), {"line 2", "unknown format version", "qcar-measured/2"});
  g.meta = "# format: something-else\n";
  expect_refused(g.text(), {"line 1", "format"});
}

TEST(MeasuredCsv, RefusesBadModeAndInputHold) {
  Gen g;
  g.meta = "# mode: semi\n";
  expect_refused(g.text(), {"line 1", "mode"});
  g.meta = "# input_hold: foh\n";
  expect_refused(g.text(), {"line 1", "input_hold"});
}

TEST(MeasuredCsv, RefusesWrongFieldCount) {
  Gen g;
  g.row_hook = [&](std::size_t i, const std::string& r) { return i == 30 ? r + ",1" : r; };
  expect_refused(g.text(), {"line " + std::to_string(line_of_row(g, 30)), "6 fields", "5 columns"});
  g.row_hook = [&](std::size_t i, const std::string& r) { return i == 31 ? r.substr(0, r.rfind(',')) : r; };
  expect_refused(g.text(), {"line " + std::to_string(line_of_row(g, 31)), "4 fields"});
}

TEST(MeasuredCsv, RefusesDuplicateColumn) {
  Gen g;
  g.header = "t,xr,xb,xw,xb";
  expect_refused(g.text(), {"line 4", "column 'xb'", "duplicate"});
}

TEST(MeasuredCsv, RefusesBlankLineInsideDataButAcceptsTrailingBlankLines) {
  Gen g;
  g.row_hook = [&](std::size_t i, const std::string& r) { return i == 50 ? "\n" + r : r; };
  expect_refused(g.text(), {"line " + std::to_string(line_of_row(g, 50)), "blank line"});
  Gen ok;
  EXPECT_NO_THROW(qr::parse_measured_csv(ok.text() + "\n\n", "test.csv"));
}

TEST(MeasuredCsv, RoundTripIsBitExact) {
  qr::MeasuredData d;
  d.mode = "active";
  d.input_hold = qr::InputHold::Zoh;
  d.metadata["source"] = "qcar simulate";
  d.metadata["sample_rate_hz"] = "1000";
  d.columns = {"t", "xr", "xb", "xw", "ua", "p1"};
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const std::size_t n = 500;
  for (const auto& c : d.columns) d.data[c].resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    d.data["t"][i] = 1e-3 * static_cast<double>(i) + 0.1;  // inexact binary values
    d.data["xr"][i] = u(rng) * 0.05;
    d.data["xb"][i] = u(rng) * 1e-7;
    d.data["xw"][i] = std::nextafter(u(rng), 2.0);
    d.data["ua"][i] = u(rng) * 10.0;
    d.data["p1"][i] = 1e7 + u(rng) * 1e5 + (i == 3 ? 5e-324 : 0.0);
  }
  d.data["xb"][9] = 4.9406564584124654e-324;  // subnormal
  d.data["xr"][8] = -0.0;

  const auto dir = fs::temp_directory_path() / ("qcar_csv_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const auto path = (dir / "out.csv").string();
  qr::write_measured_csv(path, d);
  const auto back = qr::read_measured_csv(path);
  EXPECT_EQ(back.columns, d.columns);
  EXPECT_EQ(back.mode, d.mode);
  EXPECT_EQ(back.input_hold, d.input_hold);
  EXPECT_EQ(back.metadata.at("source"), "qcar simulate");
  for (const auto& c : d.columns) {
    ASSERT_EQ(back.col(c).size(), n);
    for (std::size_t i = 0; i < n; ++i)
      ASSERT_EQ(std::memcmp(&back.col(c)[i], &d.data[c][i], sizeof(double)), 0) << c << "[" << i << "]";
  }
  // Only the target remains in the directory: no temporary left behind.
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
  fs::remove_all(dir);
}

TEST(MeasuredCsv, WriterRefusesBadDataAndLeavesNothing) {
  const auto dir = fs::temp_directory_path() / ("qcar_csv_test2_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const auto path = (dir / "out.csv").string();
  qr::MeasuredData d;
  d.columns = {"t", "xr"};
  d.data["t"] = {0.0, 1.0, 2.0};
  d.data["xr"] = {0.0, std::nan(""), 1.0};
  EXPECT_THROW(qr::write_measured_csv(path, d), qr::FormatError);
  d.data["xr"] = {0.0, 1.0};  // length mismatch
  EXPECT_THROW(qr::write_measured_csv(path, d), qr::FormatError);
  EXPECT_FALSE(fs::exists(path));
  // Unwritable location: an error naming the path, nothing created.
  d.data["xr"] = {0.0, 1.0, 2.0};
  EXPECT_THROW(qr::write_measured_csv((dir / "no_such_dir" / "x.csv").string(), d), std::runtime_error);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 0);
  fs::remove_all(dir);
}

TEST(MeasuredCsv, ReadMissingFileNamesPath) {
  try {
    qr::read_measured_csv("/nonexistent/qcar.csv");
    ADD_FAILURE();
  } catch (const qr::FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/qcar.csv"), std::string::npos);
  }
}
