#pragma once
// The aggregate of a campaign (docs/campaign.md): results.csv (one row per
// job in job-id order: id, status, factors, figures) and report.html
// (qcar::report: each figure against each factor with the grid's means,
// distributions of a Monte Carlo or Latin hypercube, a sensitivity ranking
// by standardised regression coefficients, the failed jobs). Both are
// functions of the result files only, so a resumed campaign's aggregate
// equals an uninterrupted one's byte for byte.
#include <string>
#include <vector>

#include "qcar/campaign/campaign.h"

namespace qcar::campaign {

struct Status {
  std::size_t total = 0, ok = 0, failed = 0, missing = 0;
  std::vector<std::string> failed_ids;
};

Status status(const Campaign& c, const std::vector<Job>& jobs);

/// results.csv text.
std::string results_csv(const Campaign& c, const std::vector<Job>& jobs);
/// report.html text.
std::string report_html(const Campaign& c, const std::vector<Job>& jobs);

/// Writes OUT/results.csv and OUT/report.html (each atomically).
void write_aggregate(const Campaign& c, const std::vector<Job>& jobs);

/// Standardised regression coefficients of y on the columns of x (least
/// squares with an intercept): b_j sd(x_j) / sd(y), and R^2. Columns with no
/// spread get 0. Needs more rows than columns + 1 (else empty).
struct Sensitivity {
  std::vector<double> src;
  double r2 = 0;
};
Sensitivity standardised_regression(const std::vector<std::vector<double>>& x, const std::vector<double>& y);

}  // namespace qcar::campaign
