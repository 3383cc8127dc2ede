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

namespace qcar::diagnose {

double SensorNoise::std() const { return std::hypot(white, ar); }

namespace {

// Stationary variance of `order` cascaded AR(1) poles at rho, unit innovation.
double cascade_variance(double rho, int order) {
  const double r2 = rho * rho;
  return order == 2 ? (1 + r2) / std::pow(1 - r2, 3) : 1 / (1 - r2);
}

// The AR part's spectral shape, normalised to unit variance.
double ar_shape(double rho, int order, double w) {
  const double g = 1 / (1 - 2 * rho * std::cos(w) + rho * rho);
  return (order == 2 ? g * g : g) / cascade_variance(rho, order);
}

}  // namespace

double SensorNoise::density(double w) const { return white * white + ar * ar * ar_shape(rho, order, w); }

namespace {

// The noise's band starts above the rig's dynamics: the wheel hop and the
// road content that the model's errors follow lie below it.
constexpr double kNoiseBandHz = 15.0;
// Whittle's criterion of a fit with one value more must be lower by this much.
constexpr double kExtraValue = 2.0;

// Welch segments of a quarter second (at least 128 samples): 4 Hz bins.
int welch_length(double rate_hz) {
  int L = 128;
  while (L < rate_hz / 4) L *= 2;
  return L;
}

// Median Welch periodogram of the second difference of y: Hann windows of
// L, half overlapping, bins k = 0..L/2; scaled so that white noise of
// variance s^2 has expectation s^2 |2 sin(w/2)|^4. The median over segments
// (divided by ln 2, the median of a chi2_2 / 2) ignores the few segments a
// bump or a stick-slip transient dominates.
std::vector<double> median_welch_d2(const std::vector<double>& y, int L) {
  const int nb = L / 2 + 1;
  const auto uL = static_cast<std::size_t>(L);
  std::vector<double> d;
  d.reserve(y.size());
  for (std::size_t i = 2; i < y.size(); ++i) d.push_back(y[i] - 2 * y[i - 1] + y[i - 2]);
  std::vector<double> w(uL), cs(uL), sn(uL);
  double ws = 0;
  for (std::size_t i = 0; i < uL; ++i) {
    w[i] = 0.5 - 0.5 * std::cos(2 * M_PI * static_cast<double>(i) / L);
    ws += w[i] * w[i];
    cs[i] = std::cos(2 * M_PI * static_cast<double>(i) / L);
    sn[i] = std::sin(2 * M_PI * static_cast<double>(i) / L);
  }
  std::vector<std::vector<double>> per(static_cast<std::size_t>(nb));
  std::vector<double> x(uL);
  for (std::size_t s = 0; s + uL <= d.size(); s += uL / 2) {
    double m = 0;
    for (std::size_t i = 0; i < uL; ++i) m += d[s + i];
    m /= L;
    for (std::size_t i = 0; i < uL; ++i) x[i] = (d[s + i] - m) * w[i];
    for (std::size_t k = 0; k < static_cast<std::size_t>(nb); ++k) {
      double re = 0, im = 0;
      for (std::size_t i = 0; i < uL; ++i) {
        const std::size_t j = (k * i) % uL;
        re += x[i] * cs[j];
        im -= x[i] * sn[j];
      }
      per[k].push_back((re * re + im * im) / ws);
    }
  }
  std::vector<double> P(static_cast<std::size_t>(nb), 0.0);
  for (std::size_t k = 0; k < P.size(); ++k) {
    auto& v = per[k];
    if (v.empty()) continue;
    std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
    P[k] = v[v.size() / 2] / std::log(2.0);
  }
  return P;
}

struct Band {
  std::vector<double> w, d2, p;
};

// Whittle's criterion sum log S + P / S of the shape S = v h(rho, frac,
// order) on the band, v at its best, mean(P / h).
double whittle(const Band& b, double rho, double frac, int order, double* v_out) {
  double acc = 0;
  std::vector<double> h(b.p.size());
  for (std::size_t k = 0; k < b.p.size(); ++k) {
    h[k] = b.d2[k] * ((1 - frac) + (frac > 0 ? frac * ar_shape(rho, order, b.w[k]) : 0.0));
    acc += b.p[k] / h[k];
  }
  const double v = acc / static_cast<double>(b.p.size());
  double l = 0;
  for (std::size_t k = 0; k < b.p.size(); ++k) l += std::log(v * h[k]) + b.p[k] / (v * h[k]);
  *v_out = v;
  return l;
}

}  // namespace

SensorNoise sensor_noise(const std::vector<double>& y, double rate_hz, const std::vector<double>* known,
                         double band_lo_hz, double fixed_rho, int fixed_order, double fixed_frac,
                         double min_evidence) {
  SensorNoise out;
  if (!(rate_hz > 0)) return out;
  const int L = welch_length(rate_hz);
  if (y.size() < static_cast<std::size_t>(3 * L)) return out;
  auto P = median_welch_d2(y, L);
  if (known != nullptr && known->size() == y.size()) {
    const auto Pk = median_welch_d2(*known, L);
    for (std::size_t k = 0; k < P.size(); ++k) P[k] = std::max(P[k] - Pk[k], 0.1 * P[k]);
  }
  out.band_lo_hz = band_lo_hz > 0 ? band_lo_hz : std::max(kNoiseBandHz, rate_hz / 100);
  const int k0 = std::max(1, static_cast<int>(std::ceil(out.band_lo_hz / rate_hz * L)));
  Band b;
  for (int k = k0; k <= L / 2; ++k) {
    const double om = 2 * M_PI * k / L;
    b.w.push_back(om);
    b.d2.push_back(std::pow(2 * std::sin(om / 2), 4));
    b.p.push_back(P[static_cast<std::size_t>(k)]);
  }
  if (b.p.size() < 8) return out;
  double v0 = 0;
  const double l0 = whittle(b, 0, 0, 1, &v0);
  double best = l0, br = 0, bf = 0, bv = v0;
  int bo = 1;
  for (int order = 1; order <= 2; ++order) {
    if (fixed_order > 0 && order != fixed_order) continue;
    for (double rho = 0.05; rho < 0.9951; rho += 0.005) {
      const double r = fixed_rho >= 0 ? fixed_rho : rho;
      for (double f = 0.04; f <= 1.0001; f += 0.04) {
        const double frac = fixed_frac >= 0 ? fixed_frac : f;
        double v = 0;
        // A white part beside the AR one is one value more: it must gain
        // more than kExtraValue to be taken (the band alone leaves the mix
        // of the two loosely determined, and with it the low-frequency level).
        const double l = whittle(b, r, std::min(frac, 1.0), order, &v) + (frac < 0.999 ? kExtraValue : 0.0);
        if (l < best) {
          best = l;
          br = r;
          bf = std::min(frac, 1.0);
          bv = v;
          bo = order;
        }
        if (fixed_frac >= 0) break;
      }
      if (fixed_rho >= 0) break;
    }
  }
  out.evidence = l0 - best;
  out.coloured = fixed_rho >= 0 ? out.evidence >= 0 : out.evidence >= min_evidence;
  if (out.coloured) {
    out.white = std::sqrt(bv * (1 - bf));
    out.ar = std::sqrt(bv * bf);
    out.rho = br;
    out.order = bo;
  } else {
    out.white = std::sqrt(v0);
  }
  return out;
}

std::vector<double> sample_noise(const SensorNoise& m, std::size_t n, std::mt19937_64& gen) {
  std::normal_distribution<double> unit(0.0, 1.0);
  std::vector<double> e(n);
  const double k = m.ar / std::sqrt(cascade_variance(m.rho, m.order));
  double a1 = 0, a2 = 0;
  // Start in the stationary state: run the poles in first.
  const int warm = m.ar > 0 ? static_cast<int>(20 / std::max(1 - m.rho, 1e-3)) : 0;
  for (int i = 0; i < warm; ++i) {
    a1 = m.rho * a1 + unit(gen);
    a2 = m.rho * a2 + a1;
  }
  for (std::size_t i = 0; i < n; ++i) {
    a1 = m.rho * a1 + unit(gen);
    a2 = m.rho * a2 + a1;
    e[i] = k * (m.order == 2 ? a2 : a1) + m.white * unit(gen);
  }
  return e;
}

namespace {

double sample_corr(const std::vector<double>& a, const std::vector<double>& b, int lag, double ma, double mb,
                   double norm) {
  // sum over i of (a_i - ma)(b_{i - lag} - mb) / norm
  const long n = static_cast<long>(std::min(a.size(), b.size()));
  double s = 0;
  for (long i = std::max(0, lag); i < n && i - lag < n; ++i)
    s += (a[static_cast<std::size_t>(i)] - ma) * (b[static_cast<std::size_t>(i - lag)] - mb);
  return s / norm;
}

void finish(ResidualTest& t) {
  for (std::size_t i = 0; i < t.values.size(); ++i) {
    const double v = std::abs(t.values[i]);
    if (v > t.bound99) ++t.outside;
    if (v > std::abs(t.peak)) {
      t.peak = t.values[i];
      t.peak_lag = t.min_lag + static_cast<int>(i);
    }
  }
}

}  // namespace

ResidualTest whiteness_test(const std::vector<double>& e, int lags) {
  ResidualTest t;
  t.min_lag = 1;
  const std::size_t n = e.size();
  t.bound99 = n > 0 ? 2.576 / std::sqrt(static_cast<double>(n)) : 0.0;
  t.values = autocorrelation(e, lags);
  finish(t);
  return t;
}

ResidualTest independence_test(const std::vector<double>& e, const std::vector<double>& u, int lags,
                               const std::string& input) {
  ResidualTest t;
  t.input = input;
  t.min_lag = -lags;
  const std::size_t n = std::min(e.size(), u.size());
  t.bound99 = n > 0 ? 2.576 / std::sqrt(static_cast<double>(n)) : 0.0;
  if (n < 2) return t;
  const double me = std::accumulate(e.begin(), e.begin() + static_cast<long>(n), 0.0) / static_cast<double>(n);
  const double mu = std::accumulate(u.begin(), u.begin() + static_cast<long>(n), 0.0) / static_cast<double>(n);
  double se = 0, su = 0;
  for (std::size_t i = 0; i < n; ++i) {
    se += (e[i] - me) * (e[i] - me);
    su += (u[i] - mu) * (u[i] - mu);
  }
  const double norm = std::sqrt(se * su);
  for (int k = -lags; k <= lags; ++k) t.values.push_back(norm > 0 ? sample_corr(e, u, k, me, mu, norm) : 0.0);
  finish(t);
  return t;
}

}  // namespace qcar::diagnose
