// Measured-data CSV, format version 1 (docs/measured-data-format.md).
#include "qcar/recorder/measured_csv.h"


#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>
#include <string_view>

#include <fmt/format.h>

#include "atomic_file.h"

namespace qcar::recorder {

namespace {

constexpr std::string_view kFormatV1 = "qcar-measured/1";
constexpr std::string_view kFormatPrefix = "qcar-measured/";
constexpr std::size_t kMinRows = 100;       // format rule: fewer rows are refused
constexpr double kStepTolerance = 0.01;     // format rule: step within 1 % of the median

std::string_view trim(std::string_view s) {
  const auto ws = [](char c) { return c == ' ' || c == '\t' || c == '\r'; };
  while (!s.empty() && ws(s.front())) s.remove_prefix(1);
  while (!s.empty() && ws(s.back())) s.remove_suffix(1);
  return s;
}

// "file:line: column N 'name': what" - every refusal names file, line and column.
[[noreturn]] void refuse(const std::string& origin, std::size_t line, const std::string& column,
                         const std::string& what) {
  if (column.empty())
    throw FormatError(fmt::format("read_measured_csv: {}: line {}: {}", origin, line, what));
  throw FormatError(
      fmt::format("read_measured_csv: {}: line {}: column '{}': {}", origin, line, column, what));
}

std::vector<std::string_view> split_fields(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  for (;;) {
    const auto comma = line.find(',', start);
    if (comma == std::string_view::npos) {
      out.push_back(trim(line.substr(start)));
      return out;
    }
    out.push_back(trim(line.substr(start, comma - start)));
    start = comma + 1;
  }
}

// Parses the whole field as a double; nullopt if it is not a number.
std::optional<double> parse_double(std::string_view f) {
  if (!f.empty() && f.front() == '+') f.remove_prefix(1);
  if (f.empty()) return std::nullopt;
  double v = 0.0;
  const auto [p, ec] = std::from_chars(f.data(), f.data() + f.size(), v);
  if (ec != std::errc() || p != f.data() + f.size()) return std::nullopt;
  return v;
}

double median(std::vector<double> v) {
  if (v.empty()) throw FormatError("median: no values");
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  if (v.size() % 2 == 1) return *mid;
  const double hi = *mid;
  const double lo = *std::max_element(v.begin(), mid);
  return 0.5 * (lo + hi);
}

std::vector<double> steps_of(const std::vector<double>& t) {
  std::vector<double> d;
  d.reserve(t.size() > 0 ? t.size() - 1 : 0);
  for (std::size_t i = 1; i < t.size(); ++i) d.push_back(t[i] - t[i - 1]);
  return d;
}

std::string format_double(double v) {
  char buf[64];
  const auto [p, ec] = std::to_chars(buf, buf + sizeof buf, v);  // shortest round-trip form
  if (ec != std::errc()) throw FormatError("format_measured_csv: cannot format a value");
  return std::string(buf, p);
}

}  // namespace

const std::vector<double>& MeasuredData::col(const std::string& c) const {
  const auto it = data.find(c);
  if (it == data.end())
    throw FormatError(fmt::format("MeasuredData::col: {}: no column '{}'",
                                  origin.empty() ? "<data>" : origin, c));
  return it->second;
}

double MeasuredData::step() const {
  const auto& t = col("t");
  if (t.size() < 2)
    throw FormatError(fmt::format("MeasuredData::step: {}: fewer than two samples",
                                  origin.empty() ? "<data>" : origin));
  return median(steps_of(t));
}

namespace {

/// The lines of `text` (\n or \r\n), without their ends: line number = index + 1.
std::vector<std::string_view> split_lines(const std::string& text) {
  std::vector<std::string_view> lines;
  std::string_view all(text);
  std::size_t start = 0;
  while (start < all.size()) {
    auto nl = all.find('\n', start);
    if (nl == std::string_view::npos) nl = all.size();
    auto l = all.substr(start, nl - start);
    if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
    lines.push_back(l);
    start = nl + 1;
  }
  return lines;
}

/// Where the metadata lines stopped, and the lines of the keys checked later.
struct MetadataEnd {
  std::size_t header = 0;     ///< index of the header line
  std::size_t mode_line = 0;  ///< line of 'mode:' (0: none)
  std::size_t rate_line = 0;  ///< line of 'sample_rate_hz:' (0: none)
};

/// The '#' lines (and blank lines) before the header into d.metadata, each known key checked.
MetadataEnd read_metadata(const std::vector<std::string_view>& lines, const std::string& origin, MeasuredData& d) {
  std::size_t i = 0;
  std::size_t mode_line = 0;
  std::size_t rate_line = 0;
  for (; i < lines.size(); ++i) {
    const auto l = trim(lines[i]);
    if (l.empty()) continue;
    if (l.front() != '#') break;
    auto body = trim(l.substr(1));
    const auto colon = body.find(':');
    if (colon == std::string_view::npos) continue;  // a plain comment
    const std::string key(trim(body.substr(0, colon)));
    const std::string value(trim(body.substr(colon + 1)));
    if (key.empty()) continue;
    d.metadata[key] = value;
    const std::size_t lineno = i + 1;
    if (key == "format") {
      if (value.rfind(kFormatPrefix, 0) != 0)
        refuse(origin, lineno, "", fmt::format("metadata 'format: {}' is not a qcar-measured format "
                                               "(expected '{}')", value, kFormatV1));
      if (value != kFormatV1)
        refuse(origin, lineno, "", fmt::format("unknown format version '{}' (this reader knows '{}')",
                                               value, kFormatV1));
    } else if (key == "mode") {
      if (value != "passive" && value != "active")
        refuse(origin, lineno, "",
               fmt::format("metadata 'mode: {}' must be 'passive' or 'active'", value));
      d.mode = value;
      mode_line = lineno;
    } else if (key == "input_hold") {
      if (value == "smooth") d.input_hold = InputHold::Smooth;
      else if (value == "zoh") d.input_hold = InputHold::Zoh;
      else
        refuse(origin, lineno, "",
               fmt::format("metadata 'input_hold: {}' must be 'smooth' or 'zoh'", value));
    } else if (key == "sample_rate_hz") {
      const auto r = parse_double(value);
      if (!r || !std::isfinite(*r) || *r <= 0.0)
        refuse(origin, lineno, "",
               fmt::format("metadata 'sample_rate_hz: {}' must be a positive number", value));
      rate_line = lineno;
    }
  }
  if (i == lines.size()) refuse(origin, lines.size(), "", "no header line (only metadata)");
  return {i, mode_line, rate_line};
}

/// The header into d.columns (names unique, the mode's required columns present).
void read_header(std::string_view line, std::size_t header_line, const std::string& origin,
                 const std::optional<std::string>& mode, std::size_t mode_line, MeasuredData& d) {
  const auto names = split_fields(line);
  {
    std::set<std::string> seen;
    for (std::size_t k = 0; k < names.size(); ++k) {
      const std::string n(names[k]);
      if (n.empty())
        refuse(origin, header_line, fmt::format("#{}", k + 1), "empty column name in header");
      if (!seen.insert(n).second) refuse(origin, header_line, n, "duplicate column in header");
      d.columns.push_back(n);
    }
  }
  std::vector<std::string> required = {"t", "xr", "xb", "xw"};
  const bool active = (mode && *mode == "active") || (d.mode && *d.mode == "active");
  if (mode && *mode != "passive" && *mode != "active")
    throw FormatError(fmt::format("read_measured_csv: {}: requested mode '{}' must be 'passive' or "
                                  "'active'", origin, *mode));
  if (active) required.push_back("ua");
  for (const auto& r : required) {
    if (std::find(d.columns.begin(), d.columns.end(), r) == d.columns.end()) {
      std::string why = "missing required column";
      if (r == "ua")
        why += (mode && *mode == "active")
                   ? " (needed by the requested active mode)"
                   : fmt::format(" (needed by 'mode: active' on line {})", mode_line);
      refuse(origin, header_line, r, why);
    }
  }
}

/// The data rows after the header (at index `header`) into d.data; returns the line number of each row.
std::vector<std::size_t> read_rows(const std::vector<std::string_view>& lines, std::size_t header,
                                   const std::string& origin, MeasuredData& d) {
  std::size_t i = header;
  std::vector<std::vector<double>*> cols;
  for (const auto& c : d.columns) cols.push_back(&d.data[c]);
  std::vector<std::size_t> row_line;  // line number of each data row
  for (++i; i < lines.size(); ++i) {
    const std::size_t lineno = i + 1;
    if (trim(lines[i]).empty()) {
      // Blank lines are allowed only at the end of the file.
      bool rest_blank = true;
      for (std::size_t j = i; j < lines.size(); ++j) rest_blank = rest_blank && trim(lines[j]).empty();
      if (rest_blank) break;
      refuse(origin, lineno, "", "blank line inside the data");
    }
    const auto fields = split_fields(lines[i]);
    if (fields.size() != cols.size())
      refuse(origin, lineno, "",
             fmt::format("row has {} fields, header has {} columns", fields.size(), cols.size()));
    for (std::size_t k = 0; k < fields.size(); ++k) {
      const auto v = parse_double(fields[k]);
      if (!v)
        refuse(origin, lineno, d.columns[k],
               fmt::format("non-numeric value '{}'", std::string(fields[k])));
      if (!std::isfinite(*v))
        refuse(origin, lineno, d.columns[k],
               fmt::format("non-finite value '{}'", std::string(fields[k])));
      cols[k]->push_back(*v);
    }
    row_line.push_back(lineno);
  }
  return row_line;
}

/// At least kMinRows rows, and the time column's checks.
void check_time(const MeasuredData& d, const std::vector<std::size_t>& row_line, std::size_t header_line,
                std::size_t rate_line, const std::string& origin) {
  const std::size_t n = row_line.size();
  if (n < kMinRows)
    refuse(origin, n ? row_line.back() : header_line, "",
           fmt::format("only {} data rows, at least {} required", n, kMinRows));

  // Time: strictly increasing, uniform step within 1 % of the median.
  const auto& t = d.data.at("t");
  for (std::size_t r = 1; r < n; ++r)
    if (!(t[r] > t[r - 1]))
      refuse(origin, row_line[r], "t",
             fmt::format("time not strictly increasing ({} after {} on line {})", format_double(t[r]),
                         format_double(t[r - 1]), row_line[r - 1]));
  const auto dt = steps_of(t);
  const double h = median(dt);
  for (std::size_t r = 0; r < dt.size(); ++r)
    if (std::abs(dt[r] - h) > kStepTolerance * h)
      refuse(origin, row_line[r + 1], "t",
             fmt::format("time step {} differs from the median step {} by more than {} %",
                         format_double(dt[r]), format_double(h), 100.0 * kStepTolerance));
  if (auto it = d.metadata.find("sample_rate_hz"); it != d.metadata.end()) {
    const double rate = *parse_double(it->second);
    if (std::abs(1.0 / rate - h) > kStepTolerance * h)
      refuse(origin, rate_line, "t",
             fmt::format("median step {} s disagrees with 'sample_rate_hz: {}' (step {} s)",
                         format_double(h), it->second, format_double(1.0 / rate)));
  }
}

}  // namespace

MeasuredData parse_measured_csv(const std::string& text, const std::string& origin,
                                const std::optional<std::string>& mode) {
  MeasuredData d;
  d.origin = origin;

  const auto lines = split_lines(text);
  if (text.find_first_not_of(" \t\r\n") == std::string::npos) refuse(origin, 1, "", "empty file (no header, no data)");

  const MetadataEnd meta = read_metadata(lines, origin, d);
  const std::size_t header_line = meta.header + 1;
  read_header(lines[meta.header], header_line, origin, mode, meta.mode_line, d);
  const auto row_line = read_rows(lines, meta.header, origin, d);
  check_time(d, row_line, header_line, meta.rate_line, origin);
  return d;
}

MeasuredData read_measured_csv(const std::string& path, const std::optional<std::string>& mode) {
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw FormatError(fmt::format("read_measured_csv: cannot open '{}': {}", path,
                                  std::strerror(errno)));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad())
    throw FormatError(fmt::format("read_measured_csv: error reading '{}'", path));
  return parse_measured_csv(ss.str(), path, mode);
}

std::string format_measured_csv(const MeasuredData& d) {
  const std::string who = d.origin.empty() ? "<data>" : d.origin;
  std::vector<std::string> columns = d.columns;
  if (columns.empty())
    for (const auto& [k, v] : d.data) columns.push_back(k);
  if (columns.empty()) throw FormatError(fmt::format("format_measured_csv: {}: no columns", who));
  std::set<std::string> seen;
  std::vector<const std::vector<double>*> cols;
  for (const auto& c : columns) {
    if (c.empty() || c.find_first_of(",\r\n") != std::string::npos || c.front() == '#')
      throw FormatError(fmt::format("format_measured_csv: {}: invalid column name '{}'", who, c));
    if (!seen.insert(c).second)
      throw FormatError(fmt::format("format_measured_csv: {}: duplicate column '{}'", who, c));
    const auto it = d.data.find(c);
    if (it == d.data.end())
      throw FormatError(fmt::format("format_measured_csv: {}: column '{}' has no data", who, c));
    cols.push_back(&it->second);
  }
  const std::size_t n = cols.front()->size();
  for (std::size_t k = 0; k < cols.size(); ++k)
    if (cols[k]->size() != n)
      throw FormatError(fmt::format("format_measured_csv: {}: column '{}' has {} samples, '{}' has {}",
                                    who, columns[k], cols[k]->size(), columns[0], n));

  std::string out;
  out.reserve(64 + n * cols.size() * 24);
  const auto meta = [&](const std::string& k, const std::string& v) {
    if (k.find_first_of(":\r\n") != std::string::npos || v.find_first_of("\r\n") != std::string::npos)
      throw FormatError(fmt::format("format_measured_csv: {}: metadata '{}' cannot be written", who, k));
    out += fmt::format("# {}: {}\n", k, v);
  };
  meta("format", std::string(kFormatV1));
  if (d.mode) meta("mode", *d.mode);
  meta("input_hold", d.input_hold == InputHold::Zoh ? "zoh" : "smooth");
  for (const auto& [k, v] : d.metadata)
    if (k != "format" && k != "mode" && k != "input_hold") meta(k, v);
  for (std::size_t k = 0; k < columns.size(); ++k) {
    if (k) out += ',';
    out += columns[k];
  }
  out += '\n';
  char buf[64];
  for (std::size_t r = 0; r < n; ++r) {
    for (std::size_t k = 0; k < cols.size(); ++k) {
      const double v = (*cols[k])[r];
      if (!std::isfinite(v))
        throw FormatError(fmt::format("format_measured_csv: {}: row {} column '{}': non-finite value",
                                      who, r + 1, columns[k]));
      if (k) out += ',';
      const auto [p, ec] = std::to_chars(buf, buf + sizeof buf, v);  // shortest round-trip
      if (ec != std::errc()) throw FormatError("format_measured_csv: cannot format a value");
      out.append(buf, p);
    }
    out += '\n';
  }
  return out;
}

void write_measured_csv(const std::string& path, const MeasuredData& d) {
  const std::string text = format_measured_csv(d);  // all checks before touching the disk
  write_file_atomically(path, text, "write_measured_csv");
}

}  // namespace qcar::recorder
