// results.csv and report.html from the result files (aggregate.h).
#include "qcar/campaign/aggregate.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <set>

#include <Eigen/Dense>
#include <fmt/format.h>

#include "qcar/campaign/runner.h"
#include "qcar/config/provenance.h"
#include "qcar/report/page.h"
#include "qcar/report/plot.h"

namespace qcar::campaign {
namespace {

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char ch : s) {
    if (ch == '"') q += '"';
    q += ch;
  }
  return q + "\"";
}

std::string json_text(const ordered_json& v) {
  if (v.is_null()) return "";
  if (v.is_number_float()) return fmt::format("{}", v.get<double>());
  if (v.is_number()) return v.dump();
  if (v.is_string()) return v.get<std::string>();
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  return v.dump();
}

struct Row {
  const Job* job = nullptr;
  std::optional<ordered_json> result;
  bool ok() const { return result && result->value("status", "") == "ok"; }
  double figure(const std::string& name) const {
    if (!ok()) return std::nan("");
    const auto& f = (*result)["figures"];
    return f.contains(name) && f[name].is_number() ? f[name].get<double>() : std::nan("");
  }
};

std::vector<Row> rows_of(const Campaign& c, const std::vector<Job>& jobs) {
  std::vector<Row> rows;
  for (const auto& j : jobs) rows.push_back({&j, read_result(c, j.id)});
  return rows;
}

// A factor's values as numbers: itself, or the index of its level in the
// order the design lists them (strings, booleans).
struct Axis {
  std::string key;
  bool categorical = false;
  std::vector<std::string> levels;  // categorical: level names by index
  std::vector<double> x;            // per job
};

Axis factor_axis(const Campaign& c, std::size_t k, const std::vector<Job>& jobs) {
  Axis a;
  const Factor& f = c.factors[k];
  a.key = f.key;
  for (const auto& j : jobs)
    if (!std::holds_alternative<double>(j.factors[k].second)) a.categorical = true;
  if (a.categorical) {
    for (const auto& v : f.dist.values) {
      const std::string s = format_value(v);
      if (std::find(a.levels.begin(), a.levels.end(), s) == a.levels.end()) a.levels.push_back(s);
    }
    for (const auto& j : jobs) {
      const std::string s = format_value(j.factors[k].second);
      auto it = std::find(a.levels.begin(), a.levels.end(), s);
      if (it == a.levels.end()) {
        a.levels.push_back(s);
        it = a.levels.end() - 1;
      }
      a.x.push_back(static_cast<double>(it - a.levels.begin()));
    }
  } else {
    for (const auto& j : jobs) a.x.push_back(std::get<double>(j.factors[k].second));
  }
  return a;
}

std::string plot_id(const std::string& s) {
  std::string id;
  for (char ch : s) id += std::isalnum(static_cast<unsigned char>(ch)) ? ch : '-';
  return id;
}

std::string unit_of(const std::string& figure) {
  const std::string f = figure.substr(figure.rfind('.') == std::string::npos ? 0 : figure.rfind('.') + 1);
  if (f == "ab_rms" || f == "aw_rms" || f == "ab_max") return "m/s^2";
  if (f == "vdv") return "m/s^1.75";
  if (f == "travel_max" || f == "travel_rms" || f == "tyre_defl_rms") return "m";
  if (f == "tyre_load_max" || f == "tyre_load_rms") return "N";
  if (f == "ua_max") return "V";
  if (f == "gain_pct") return "%";
  return "";
}

}  // namespace

Sensitivity standardised_regression(const std::vector<std::vector<double>>& x, const std::vector<double>& y) {
  Sensitivity s;
  const std::size_t n = y.size(), p = x.size();
  if (n < p + 2) return s;
  const auto sd = [](const std::vector<double>& v) {
    double m = 0;
    for (double a : v) m += a;
    m /= static_cast<double>(v.size());
    double q = 0;
    for (double a : v) q += (a - m) * (a - m);
    return std::sqrt(q / static_cast<double>(v.size() - 1));
  };
  const double sy = sd(y);
  s.src.assign(p, 0.0);
  if (!(sy > 0)) return s;
  std::vector<std::size_t> used;
  for (std::size_t j = 0; j < p; ++j)
    if (sd(x[j]) > 0) used.push_back(j);
  Eigen::MatrixXd a(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(used.size() + 1));
  Eigen::VectorXd b(static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) {
    a(static_cast<Eigen::Index>(i), 0) = 1;
    for (std::size_t k = 0; k < used.size(); ++k) a(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(k + 1)) = x[used[k]][i];
    b(static_cast<Eigen::Index>(i)) = y[i];
  }
  const Eigen::VectorXd coef = a.colPivHouseholderQr().solve(b);
  const Eigen::VectorXd r = b - a * coef;
  const double ss_res = r.squaredNorm();
  const double ss_tot = sy * sy * static_cast<double>(n - 1);
  s.r2 = 1 - ss_res / ss_tot;
  for (std::size_t k = 0; k < used.size(); ++k) s.src[used[k]] = coef(static_cast<Eigen::Index>(k + 1)) * sd(x[used[k]]) / sy;
  return s;
}

Status status(const Campaign& c, const std::vector<Job>& jobs) {
  Status s;
  s.total = jobs.size();
  for (const auto& j : jobs) {
    const auto r = read_result(c, j.id);
    if (!r) ++s.missing;
    else if (r->value("status", "") == "ok") ++s.ok;
    else {
      ++s.failed;
      s.failed_ids.push_back(j.id);
    }
  }
  return s;
}

std::string results_csv(const Campaign& c, const std::vector<Job>& jobs) {
  std::string out = "job,status";
  const auto field = [&](const std::string& text) {
    out += ',';
    out += csv_field(text);
  };
  for (const auto& f : c.factors) field(f.key);
  for (const auto& f : c.figures) field(f);
  out += "\n";
  for (const auto& row : rows_of(c, jobs)) {
    out += row.job->id;
    field(row.result ? row.result->value("status", "?") : std::string("missing"));
    for (const auto& [k, v] : row.job->factors) field(format_value(v));
    for (const auto& f : c.figures) {
      out += ",";
      if (row.ok() && (*row.result)["figures"].contains(f)) out += csv_field(json_text((*row.result)["figures"][f]));
    }
    out += "\n";
  }
  return out;
}

std::string report_html(const Campaign& c, const std::vector<Job>& jobs) {
  const auto rows = rows_of(c, jobs);
  const Status st = status(c, jobs);
  report::Page page(fmt::format("qcar campaign {}", c.name));
  page.heading(fmt::format("Campaign {}", c.name), 1);
  std::vector<std::string> factor_names;
  for (const auto& f : c.factors) factor_names.push_back(f.key);
  page.facts({{"campaign file", c.file},
              {"command", to_string(c.command)},
              {"design", to_string(c.design) + (c.design == Design::Grid ? "" : fmt::format(" ({} samples, seed {})", c.samples, c.seed))},
              {"factors", fmt::format("{}", fmt::join(factor_names, ", "))},
              {"jobs", fmt::format("{} ({} ok, {} failed, {} without a result)", st.total, st.ok, st.failed, st.missing)},
              {"qcar", config::qcar_version() + " (" + config::qcar_commit() + ")"}},
             "campaign-facts");

  // Figures with at least one finite value among the jobs that succeeded.
  std::vector<std::string> numeric;
  for (const auto& f : c.figures)
    if (std::any_of(rows.begin(), rows.end(), [&](const Row& r) { return std::isfinite(r.figure(f)); })) numeric.push_back(f);
  std::vector<Axis> axes;
  for (std::size_t k = 0; k < c.factors.size(); ++k) axes.push_back(factor_axis(c, k, jobs));

  page.heading("Figures against factors", 2, "scatter");
  page.paragraph(c.design == Design::Grid
                     ? "Each job is a point; the line joins the mean of the jobs at each level of the factor (the grid's main effect)."
                     : "Each job is a point; the line joins the means of the jobs in ten equal bins of the factor.");
  const auto& pal = report::palette();
  // Points and means split by a text factor of few levels (the law, the
  // mode...), so that the comparison shows in every plot.
  std::optional<std::size_t> group;
  for (std::size_t k = 0; k < axes.size(); ++k)
    if (axes[k].categorical && axes[k].levels.size() <= 6 &&
        (!group || c.factors[k].target == Target::Law || c.factors[k].target == Target::Mode))
      group = k;
  if (group) page.paragraph(fmt::format("Colours: the levels of {}.", axes[*group].key));
  for (const auto& fig : numeric) {
    for (std::size_t k = 0; k < axes.size(); ++k) {
      const Axis& a = axes[k];
      const bool split = group && *group != k;
      const std::size_t ng = split ? axes[*group].levels.size() : 1;
      report::Plot p(fmt::format("fig-{}-vs-{}", plot_id(fig), plot_id(a.key)), fmt::format("{} against {}", fig, a.key));
      std::string xlabel = a.key;
      if (a.categorical) {
        std::vector<std::string> l;
        for (std::size_t i = 0; i < a.levels.size(); ++i) l.push_back(fmt::format("{} = {}", i, a.levels[i]));
        xlabel += fmt::format(" ({})", fmt::join(l, ", "));
      }
      std::size_t shown = 0;
      double lo = INFINITY, hi = -INFINITY;
      for (std::size_t g = 0; g < ng; ++g) {
        std::vector<double> xs, ys;
        for (std::size_t i = 0; i < rows.size(); ++i) {
          const double y = rows[i].figure(fig);
          if (!std::isfinite(y)) continue;
          if (split && axes[*group].x[i] != static_cast<double>(g)) continue;
          xs.push_back(a.x[i]);
          ys.push_back(y);
        }
        if (xs.empty()) continue;
        shown += xs.size();
        // Means per level (grid, text factors) or per tenth of the range.
        std::map<double, std::pair<double, int>> groups;
        const bool levels = c.design == Design::Grid || a.categorical;
        const double x0 = *std::min_element(a.x.begin(), a.x.end()), x1 = *std::max_element(a.x.begin(), a.x.end());
        lo = std::min(lo, x0);
        hi = std::max(hi, x1);
        for (std::size_t i = 0; i < xs.size(); ++i) {
          double key = xs[i];
          if (!levels && x1 > x0) {
            const int b = std::min(9, static_cast<int>((xs[i] - x0) / (x1 - x0) * 10));
            key = x0 + (b + 0.5) * (x1 - x0) / 10;
          }
          groups[key].first += ys[i];
          groups[key].second += 1;
        }
        std::vector<double> mx, my;
        for (const auto& [x, v] : groups) {
          mx.push_back(x);
          my.push_back(v.first / v.second);
        }
        const std::string name = split ? fmt::format("{} = {}", axes[*group].key, axes[*group].levels[g]) : std::string("jobs");
        const std::string& colour = pal[g % pal.size()];
        report::Series pts;
        pts.name = name;
        pts.x = xs;
        pts.y = ys;
        pts.kind = report::Kind::Points;
        pts.color = colour;
        pts.width = 2.5;
        p.add(pts);
        report::Series mean;
        mean.name = fmt::format("{}{}", split ? name + ": mean" : std::string("mean"), levels ? " per level" : " per bin");
        mean.x = mx;
        mean.y = my;
        mean.color = colour;
        mean.dashed = split && g > 0;
        p.add(mean);
      }
      if (!shown) continue;
      const double margin = hi > lo ? 0.05 * (hi - lo) : 0.5;
      p.x(report::Axis(xlabel, "", false, lo - (a.categorical ? 0.5 : margin), hi + (a.categorical ? 0.5 : margin)));
      p.y(report::Axis(fig, unit_of(fig)));
      p.size(620, 260);
      page.figure(p, fmt::format("{} of each job against {}; {} jobs with a value.", fig, a.key, shown));
    }
  }

  if (c.design != Design::Grid && !numeric.empty()) {
    page.heading("Distributions", 2, "distributions");
    for (const auto& fig : numeric) {
      std::vector<double> ys;
      for (const auto& r : rows)
        if (std::isfinite(r.figure(fig))) ys.push_back(r.figure(fig));
      double m = 0;
      for (double y : ys) m += y;
      m /= static_cast<double>(ys.size());
      std::vector<double> sorted = ys;
      std::sort(sorted.begin(), sorted.end());
      const auto q = [&](double p) { return sorted[std::min(sorted.size() - 1, static_cast<std::size_t>(p * static_cast<double>(sorted.size())))]; };
      report::Plot p(fmt::format("hist-{}", plot_id(fig)), fmt::format("distribution of {}", fig));
      p.x(report::Axis(fig, unit_of(fig)));
      p.y(report::Axis("jobs", ""));
      p.size(620, 240);
      p.add(report::histogram("jobs", ys, std::clamp(static_cast<int>(std::sqrt(static_cast<double>(ys.size()))), 5, 30)));
      page.figure(p, fmt::format("{} over {} jobs: mean {:.6g}, 5 % {:.6g}, median {:.6g}, 95 % {:.6g}.", fig, ys.size(), m,
                                 q(0.05), q(0.5), q(0.95)));
    }
  }

  if (!numeric.empty() && !axes.empty()) {
    page.heading("Sensitivity", 2, "sensitivity");
    page.paragraph("Standardised regression coefficients (SRC): the linear least-squares fit of each figure on all factors "
                   "(levels of a text factor by their index), each coefficient times the factor's standard deviation over "
                   "the figure's. |SRC| ranks the factors; R^2 says how much of the spread the linear fit explains.");
    std::vector<std::string> header{"figure"};
    for (const auto& a : axes) header.push_back(fmt::format("SRC {}", a.key));
    header.push_back("R^2");
    header.push_back("ranking");
    std::vector<std::vector<std::string>> table;
    for (const auto& fig : numeric) {
      std::vector<std::vector<double>> x(axes.size());
      std::vector<double> y;
      for (std::size_t i = 0; i < rows.size(); ++i) {
        const double v = rows[i].figure(fig);
        if (!std::isfinite(v)) continue;
        y.push_back(v);
        for (std::size_t k = 0; k < axes.size(); ++k) x[k].push_back(axes[k].x[i]);
      }
      const Sensitivity s = standardised_regression(x, y);
      std::vector<std::string> r{fig};
      if (s.src.empty()) {
        for (std::size_t k = 0; k < axes.size(); ++k) r.push_back("");
        r.push_back("");
        r.push_back("too few jobs");
      } else {
        std::vector<std::size_t> order(axes.size());
        for (std::size_t k = 0; k < order.size(); ++k) {
          order[k] = k;
          r.push_back(fmt::format("{:+.3f}", s.src[k]));
        }
        std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return std::abs(s.src[a]) > std::abs(s.src[b]); });
        r.push_back(fmt::format("{:.3f}", s.r2));
        std::vector<std::string> names;
        for (auto k : order) names.push_back(axes[k].key);
        r.push_back(fmt::format("{}", fmt::join(names, " > ")));
      }
      table.push_back(r);
    }
    page.table(header, table, "sensitivity-src");
    if (c.design == Design::Grid) {
      page.paragraph("Main effects of the grid: for each factor, the range (largest minus smallest) of the figure's mean "
                     "over the factor's levels, all other factors averaged.");
      std::vector<std::string> h{"figure"};
      for (const auto& a : axes) h.push_back(fmt::format("range over {}", a.key));
      std::vector<std::vector<std::string>> t;
      for (const auto& fig : numeric) {
        std::vector<std::string> r{fig};
        for (const auto& a : axes) {
          std::map<double, std::pair<double, int>> g;
          for (std::size_t i = 0; i < rows.size(); ++i)
            if (std::isfinite(rows[i].figure(fig))) {
              g[a.x[i]].first += rows[i].figure(fig);
              g[a.x[i]].second += 1;
            }
          double mn = INFINITY, mx = -INFINITY;
          for (const auto& [k, v] : g) {
            mn = std::min(mn, v.first / v.second);
            mx = std::max(mx, v.first / v.second);
          }
          r.push_back(g.empty() ? "" : fmt::format("{:.4g}", mx - mn));
        }
        t.push_back(r);
      }
      page.table(h, t, "sensitivity-main-effects");
    }
  }

  page.heading("Failed jobs", 2, "failed");
  std::vector<std::vector<std::string>> failed;
  for (const auto& r : rows) {
    if (!r.result || r.ok()) continue;
    std::vector<std::string> fv;
    for (const auto& [k, v] : r.job->factors) fv.push_back(fmt::format("{}={}", k, format_value(v)));
    std::string tail;
    if (r.result->contains("log_tail"))
      for (const auto& l : (*r.result)["log_tail"]) tail += l.get<std::string>() + "\n";
    failed.push_back({r.job->id, fmt::format("{}", fmt::join(fv, " ")), std::to_string(r.result->value("exit_status", 0)),
                      std::to_string(r.result->value("attempts", 0)), r.result->value("error", ""), tail});
  }
  if (failed.empty()) page.paragraph("None.");
  else page.table({"job", "factors", "exit status", "attempts", "error", "log (last lines)"}, failed, "failed-jobs");
  if (st.missing) page.paragraph(fmt::format("{} jobs have no result yet.", st.missing));
  return page.render();
}

void write_aggregate(const Campaign& c, const std::vector<Job>& jobs) {
  write_atomic(c.out + "/results.csv", results_csv(c, jobs));
  write_atomic(c.out + "/report.html", report_html(c, jobs));
}

}  // namespace qcar::campaign
