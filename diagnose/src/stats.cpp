// Residual statistics (see stats.h).
#include "qcar/diagnose/stats.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

#include <fmt/format.h>

namespace qcar::diagnose {

double rms(const std::vector<double>& x, std::size_t begin, std::size_t end) {
  end = std::min(end, x.size());
  if (begin >= end) return 0.0;
  double s = 0;
  for (std::size_t i = begin; i < end; ++i) s += x[i] * x[i];
  return std::sqrt(s / static_cast<double>(end - begin));
}

double difference_noise_std(const std::vector<double>& y) {
  // 4th-order difference: coefficients 1 -4 6 -4 1, sum of squares C(8,4) = 70.
  constexpr double kVarianceFactor = 70.0;
  // Central fraction kept, and the second moment of a unit Gaussian
  // truncated to its central kKeep: 1 - 2 a phi(a) / kKeep, a = z_{0.95}.
  constexpr double kKeep = 0.9;
  constexpr double a = 1.6448536269514722;
  const double phi = std::exp(-0.5 * a * a) / std::sqrt(2.0 * M_PI);
  const double truncated_moment = 1.0 - 2.0 * a * phi / kKeep;
  if (y.size() < 20) throw std::invalid_argument("difference_noise_std(): fewer than 20 samples");
  std::vector<double> d2;
  d2.reserve(y.size() - 4);
  for (std::size_t i = 4; i < y.size(); ++i) {
    const double d = y[i] - 4 * y[i - 1] + 6 * y[i - 2] - 4 * y[i - 3] + y[i - 4];
    d2.push_back(d * d);
  }
  const std::size_t keep = static_cast<std::size_t>(kKeep * static_cast<double>(d2.size()));
  std::nth_element(d2.begin(), d2.begin() + keep, d2.end());
  const double mean_sq = std::accumulate(d2.begin(), d2.begin() + keep, 0.0) / static_cast<double>(keep);
  return std::sqrt(mean_sq / (kVarianceFactor * truncated_moment));
}

double quantisation_step(const std::vector<double>& y) {
  std::vector<double> v(y);
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
  if (v.size() < 3) return 0.0;
  const double span = v.back() - v.front();
  if (span <= 0) return 0.0;
  std::vector<double> gaps;
  gaps.reserve(v.size() - 1);
  for (std::size_t i = 1; i < v.size(); ++i) gaps.push_back(v[i] - v[i - 1]);
  // Gaps below a relative 1e-9 of the span are rounding of a decimal print.
  const double tiny = 1e-9 * span;
  double q = std::numeric_limits<double>::infinity();
  for (double g : gaps)
    if (g > tiny) q = std::min(q, g);
  if (!std::isfinite(q)) return 0.0;
  // Accept only if (nearly) every gap is a whole multiple of q.
  std::size_t ok = 0;
  for (double g : gaps) {
    const double m = g / q;
    if (std::abs(m - std::round(m)) < 0.02) ++ok;
  }
  if (static_cast<double>(ok) < 0.98 * static_cast<double>(gaps.size())) return 0.0;
  // A grid: the span holds few steps compared with the distinct values.
  if (span / q > 1e7) return 0.0;
  return q;
}

double noise_floor(const std::vector<double>& measured, const std::vector<double>* residual) {
  double s = difference_noise_std(measured);
  if (residual != nullptr) s = std::min(s, difference_noise_std(*residual));
  const double q = quantisation_step(measured);
  return std::max(s, q / std::sqrt(12.0));
}

std::vector<double> autocorrelation(const std::vector<double>& x, int max_lag) {
  const std::size_t n = x.size();
  std::vector<double> rho(static_cast<std::size_t>(std::max(max_lag, 0)), 0.0);
  if (n < 2) return rho;
  const double mean = std::accumulate(x.begin(), x.end(), 0.0) / static_cast<double>(n);
  double c0 = 0;
  for (double v : x) c0 += (v - mean) * (v - mean);
  if (c0 <= 0) return rho;
  for (int k = 1; k <= max_lag && static_cast<std::size_t>(k) < n; ++k) {
    double ck = 0;
    for (std::size_t i = static_cast<std::size_t>(k); i < n; ++i)
      ck += (x[i] - mean) * (x[i - static_cast<std::size_t>(k)] - mean);
    rho[static_cast<std::size_t>(k - 1)] = ck / c0;
  }
  return rho;
}

double ArModel::long_run_factor() const {
  double sa = 0;
  for (double v : a) sa += v;
  if (!(variance > 0) || std::abs(1 - sa) < 1e-12) return 1.0;
  return innovation_var / ((1 - sa) * (1 - sa) * variance);
}

ArModel fit_ar(const std::vector<double>& x, int max_order) {
  ArModel m;
  const std::size_t n = x.size();
  if (n < 4) return m;
  const double mean = std::accumulate(x.begin(), x.end(), 0.0) / static_cast<double>(n);
  const int p_max = std::max(0, std::min<int>(max_order, static_cast<int>(n / 10)));
  std::vector<double> r(static_cast<std::size_t>(p_max) + 1, 0.0);
  for (int k = 0; k <= p_max; ++k) {
    double s = 0;
    for (std::size_t i = static_cast<std::size_t>(k); i < n; ++i)
      s += (x[i] - mean) * (x[i - static_cast<std::size_t>(k)] - mean);
    r[static_cast<std::size_t>(k)] = s / static_cast<double>(n);
  }
  m.variance = r[0];
  m.innovation_var = r[0];
  if (!(r[0] > 0)) {
    m.variance = m.innovation_var = 1;
    return m;
  }
  // Levinson-Durbin; keep the order at which the innovation variance stops
  // falling by 1 % per order.
  std::vector<double> a, best_a;
  double v = r[0], best_v = r[0];
  const double nn = static_cast<double>(n);
  double best_aic = nn * std::log(r[0]);
  for (int k = 1; k <= p_max; ++k) {
    double acc = r[static_cast<std::size_t>(k)];
    for (int j = 1; j < k; ++j) acc -= a[static_cast<std::size_t>(j - 1)] * r[static_cast<std::size_t>(k - j)];
    const double kappa = acc / v;
    std::vector<double> na(static_cast<std::size_t>(k));
    for (int j = 1; j < k; ++j)
      na[static_cast<std::size_t>(j - 1)] = a[static_cast<std::size_t>(j - 1)] - kappa * a[static_cast<std::size_t>(k - j - 1)];
    na[static_cast<std::size_t>(k - 1)] = kappa;
    a = std::move(na);
    v *= (1 - kappa * kappa);
    if (!(v > 0)) break;
    const double aic = nn * std::log(v) + 2.0 * k;  // Akaike's criterion picks the order
    if (aic < best_aic) {
      best_aic = aic;
      best_v = v;
      best_a = a;
    }
  }
  m.a = best_a;
  m.innovation_var = best_v;
  return m;
}

std::vector<double> whiten(const ArModel& m, const std::vector<double>& x, std::size_t begin, std::size_t end) {
  end = std::min(end, x.size());
  std::vector<double> e;
  if (begin >= end) return e;
  e.reserve(end - begin);
  const double inv = 1.0 / std::sqrt(m.innovation_var);
  for (std::size_t i = begin; i < end; ++i) {
    double v = x[i];
    for (std::size_t j = 1; j <= m.a.size() && j <= i; ++j) v -= m.a[j - 1] * x[i - j];
    e.push_back(v * inv);
  }
  return e;
}

WhitenessTest ljung_box(const std::vector<double>& x, int lags) {
  if (lags < 1) throw std::invalid_argument("ljung_box(): lags must be >= 1");
  const double n = static_cast<double>(x.size());
  if (x.size() <= static_cast<std::size_t>(lags) + 1)
    throw std::invalid_argument(fmt::format("ljung_box(): {} samples for {} lags", x.size(), lags));
  const auto rho = autocorrelation(x, lags);
  WhitenessTest t;
  t.lags = lags;
  double sum_rho = 0;
  for (int k = 1; k <= lags; ++k) {
    const double r = rho[static_cast<std::size_t>(k - 1)];
    t.q += r * r / (n - k);
    sum_rho += r;
  }
  t.q *= n * (n + 2);
  t.p_value = chi2_sf(t.q, lags);
  t.rho1 = rho[0];
  t.structured_fraction = sum_rho / lags;
  return t;
}

CrossCorrelation cross_correlation(const std::vector<double>& r, const std::vector<double>& u, int max_lag) {
  CrossCorrelation c;
  const std::size_t n = std::min(r.size(), u.size());
  if (n < 2) return c;
  const double mr = std::accumulate(r.begin(), r.begin() + static_cast<long>(n), 0.0) / static_cast<double>(n);
  const double mu = std::accumulate(u.begin(), u.begin() + static_cast<long>(n), 0.0) / static_cast<double>(n);
  double sr = 0, su = 0;
  for (std::size_t i = 0; i < n; ++i) {
    sr += (r[i] - mr) * (r[i] - mr);
    su += (u[i] - mu) * (u[i] - mu);
  }
  c.bound99 = 2.576 / std::sqrt(static_cast<double>(n));
  if (sr <= 0 || su <= 0) return c;
  const double norm = std::sqrt(sr * su);
  for (int k = 0; k <= max_lag && static_cast<std::size_t>(k) < n; ++k) {
    double s = 0;
    for (std::size_t i = static_cast<std::size_t>(k); i < n; ++i)
      s += (r[i] - mr) * (u[i - static_cast<std::size_t>(k)] - mu);
    const double rho = std::abs(s / norm);
    if (rho > c.max_abs) {
      c.max_abs = rho;
      c.at_lag = k;
    }
  }
  return c;
}

namespace {

// Series of the lower incomplete gamma (x < a + 1).
double gamma_p_series(double a, double x) {
  double sum = 1.0 / a, term = sum, ap = a;
  for (int n = 0; n < 10000; ++n) {
    ap += 1;
    term *= x / ap;
    sum += term;
    if (std::abs(term) < std::abs(sum) * 1e-15) break;
  }
  return sum * std::exp(-x + a * std::log(x) - std::lgamma(a));
}

// Continued fraction of the upper incomplete gamma (x >= a + 1), Lentz.
double gamma_q_fraction(double a, double x) {
  constexpr double tiny = 1e-300;
  double b = x + 1 - a, c = 1 / tiny, d = 1 / b, h = d;
  for (int i = 1; i < 10000; ++i) {
    const double an = -i * (i - a);
    b += 2;
    d = an * d + b;
    if (std::abs(d) < tiny) d = tiny;
    c = b + an / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1 / d;
    const double del = d * c;
    h *= del;
    if (std::abs(del - 1) < 1e-15) break;
  }
  return std::exp(-x + a * std::log(x) - std::lgamma(a)) * h;
}

}  // namespace

double gamma_q(double a, double x) {
  if (a <= 0) throw std::invalid_argument("gamma_q(): a must be > 0");
  if (x <= 0) return 1.0;
  if (x < a + 1) return 1.0 - gamma_p_series(a, x);
  return gamma_q_fraction(a, x);
}

double chi2_sf(double x, double k) { return gamma_q(0.5 * k, 0.5 * x); }

double chi2_isf(double alpha, double k) {
  if (!(alpha > 0 && alpha < 1)) throw std::invalid_argument("chi2_isf(): alpha must be in (0, 1)");
  double lo = 0, hi = std::max(1.0, k);
  while (chi2_sf(hi, k) > alpha) hi *= 2;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (chi2_sf(mid, k) > alpha) lo = mid; else hi = mid;
  }
  return 0.5 * (lo + hi);
}

Concentration concentration(const std::string& region, const std::vector<double>& r,
                            const std::vector<char>& mask, double noise_std) {
  Concentration c;
  c.region = region;
  const std::size_t n = std::min(r.size(), mask.size());
  double in = 0, out = 0, ex_in = 0, ex_all = 0;
  std::size_t n_in = 0;
  const double s2 = noise_std * noise_std;
  for (std::size_t i = 0; i < n; ++i) {
    const double e = r[i] * r[i];
    ex_all += e - s2;
    if (mask[i]) {
      in += e;
      ex_in += e - s2;
      ++n_in;
    } else {
      out += e;
    }
  }
  if (n == 0) return c;
  c.fraction_of_samples = static_cast<double>(n_in) / static_cast<double>(n);
  const std::size_t n_out = n - n_in;
  if (n_in > 0 && n_out > 0 && out > 0)
    c.power_ratio = (in / static_cast<double>(n_in)) / (out / static_cast<double>(n_out));
  c.share_of_excess = ex_all > 0 ? std::clamp(ex_in / ex_all, 0.0, 1.0) : 0.0;
  return c;
}

}  // namespace qcar::diagnose
