#pragma once
// Measured-data CSV, format version 1 (docs/measured-data-format.md).
//
// The reader refuses, naming the line and column and writing nothing: a
// missing required column, a non-numeric or non-finite value, time not
// strictly increasing, a step varying by more than 1 % from the median step,
// fewer than 100 rows, an unknown `format:` version, a mode that needs a
// column the file lacks.

#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace qcar::recorder {

class FormatError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class InputHold { Smooth, Zoh };

struct MeasuredData {
  std::map<std::string, std::string> metadata;  ///< every `# key: value` (unknown kept)
  std::optional<std::string> mode;              ///< "passive" | "active" if given
  InputHold input_hold = InputHold::Smooth;
  std::vector<std::string> columns;             ///< header order
  std::map<std::string, std::vector<double>> data;  ///< column -> samples
  std::string origin;                           ///< file path, for messages

  std::size_t rows() const { return data.empty() ? 0 : data.begin()->second.size(); }
  bool has(const std::string& c) const { return data.count(c) != 0; }
  const std::vector<double>& col(const std::string& c) const;  ///< throws FormatError naming c
  double step() const;  ///< median time step [s]
};

/// Reads and validates; `mode` (if given) is checked against the columns.
MeasuredData read_measured_csv(const std::string& path, const std::optional<std::string>& mode = {});
MeasuredData parse_measured_csv(const std::string& text, const std::string& origin,
                                const std::optional<std::string>& mode = {});

/// Writes atomically (temporary file + rename): no partial output on failure.
void write_measured_csv(const std::string& path, const MeasuredData& d);
std::string format_measured_csv(const MeasuredData& d);

}  // namespace qcar::recorder
