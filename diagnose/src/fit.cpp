// Grey-box fitting with Ceres (see fit.h).
#include "qcar/diagnose/fit.h"

#include <atomic>
#include <mutex>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <limits>
#include <thread>

#include <Eigen/Dense>
#include <ceres/ceres.h>
#include <fmt/format.h>

namespace qcar::diagnose {

std::vector<ParamSpec> Extension::specs() const {
  std::vector<ParamSpec> s;
  for (const Candidate* c : effects) s.insert(s.end(), c->params.begin(), c->params.end());
  return s;
}

std::vector<double> Extension::values(const std::vector<double>& z) const {
  const auto s = specs();
  std::vector<double> v(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) v[i] = s[i].value(z[i]);
  return v;
}

config::Params Extension::apply(const config::Params& base, const std::vector<double>& z) const {
  config::Params p = base;
  std::size_t off = 0;
  for (const Candidate* c : effects) {
    std::vector<double> v;
    for (std::size_t i = 0; i < c->params.size(); ++i) v.push_back(c->params[i].value(z[off + i]));
    off += c->params.size();
    c->apply(p, v);
  }
  return p;
}

std::vector<std::string> Extension::names() const {
  std::vector<std::string> n;
  for (const Candidate* c : effects) n.push_back(c->name);
  return n;
}

void parallel_for(std::size_t n, int threads, const std::function<void(std::size_t)>& fn) {
  const std::size_t workers = std::min<std::size_t>(n, static_cast<std::size_t>(std::max(threads, 1)));
  if (workers <= 1) {
    for (std::size_t i = 0; i < n; ++i) fn(i);
    return;
  }
  std::atomic<std::size_t> next{0};
  std::vector<std::exception_ptr> errors(workers);
  std::vector<std::thread> pool;
  for (std::size_t w = 0; w < workers; ++w)
    pool.emplace_back([&, w] {
      try {
        for (std::size_t i = next++; i < n; i = next++) fn(i);
      } catch (...) {
        errors[w] = std::current_exception();
      }
    });
  for (auto& t : pool) t.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}

namespace {
// Whitened, normalised residual of measured m vs simulated s on [begin, end)
// into out; the filter reaches back before `begin` where there are rows.
void whitened_into(const std::vector<double>& m, const std::vector<double>& s, const FitData& d, std::size_t c,
                   std::size_t begin, std::size_t end, double* out) {
  const bool ar = c < d.noise.size() && !d.noise[c].a.empty();
  if (!ar) {
    const double inv = 1.0 / d.sigma[c];
    for (std::size_t i = begin; i < end; ++i) *out++ = (m[i] - s[i]) * inv;
    return;
  }
  const ArModel& am = d.noise[c];
  const std::size_t p = am.a.size();
  const double inv = 1.0 / std::sqrt(am.innovation_var);
  for (std::size_t i = begin; i < end; ++i) {
    double v = m[i] - s[i];
    for (std::size_t j = 1; j <= p && j <= i; ++j) v -= am.a[j - 1] * (m[i - j] - s[i - j]);
    *out++ = v * inv;
  }
}
}  // namespace

std::vector<double> normalised_residual(const Trace& tr, const FitData& d, std::size_t c, std::size_t begin,
                                        std::size_t end) {
  end = std::min(end, tr.rows);
  std::vector<double> r(end > begin ? end - begin : 0);
  if (!r.empty()) whitened_into(*d.measured[c], tr.at(d.channels[c]), d, c, begin, end, r.data());
  return r;
}

std::vector<double> weighted_ssr(const Trace& tr, const FitData& d, std::size_t begin, std::size_t end) {
  std::vector<double> s(d.channels.size(), 0.0);
  for (std::size_t c = 0; c < d.channels.size(); ++c) {
    double acc = 0;
    for (double r : normalised_residual(tr, d, c, begin, end)) acc += r * r;
    s[c] = acc;
  }
  return s;
}

namespace {

class SimulationCost : public ceres::CostFunction {
 public:
  SimulationCost(const config::Params& base, const Extension& ext, const FitData& data, const FitOptions& opt,
                 std::atomic<long>& sims)
      : base_(base), ext_(ext), data_(data), opt_(opt), sims_(sims), specs_(ext.specs()) {
    set_num_residuals(static_cast<int>(data.channels.size() * data.train_rows));
    mutable_parameter_block_sizes()->push_back(static_cast<int>(specs_.size()));
  }

  /// Normalised residuals at z; false if the simulation failed.
  bool residuals(const std::vector<double>& z, double* out) const {
    ++sims_;
    Trace tr;
    const auto t0 = std::chrono::steady_clock::now();
    try {
      tr = replay(ext_.apply(base_, z), *data_.input, data_.train_rows, false, data_.max_steps);
    } catch (const std::exception& e) {
      if (std::getenv("QCAR_DIAGNOSE_DEBUG")) std::fprintf(stderr, "sim failed: %s\n", e.what());
      return false;
    }
    if (std::getenv("QCAR_DIAGNOSE_DEBUG")) {
      const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const auto v = ext_.values(z);
      std::string vs;
      for (double x : v) vs += fmt::format("{:.4g} ", x);
      std::fprintf(stderr, "sim %.3f s steps %ld roots %ld values %s\n", dt, tr.stats.steps, tr.stats.root_events, vs.c_str());
    }
    std::size_t k = 0;
    for (std::size_t c = 0; c < data_.channels.size(); ++c) {
      whitened_into(*data_.measured[c], tr.at(data_.channels[c]), data_, c, 0, data_.train_rows, out + k);
      k += data_.train_rows;
    }
    for (std::size_t i = 0; i < k; ++i)
      if (!std::isfinite(out[i])) return false;
    return true;
  }

  // Ceres asks for the residuals at a point, then (step accepted) for the
  // Jacobian at the same point: the residuals are kept for that.
  bool cached_residuals(const std::vector<double>& z, double* out) const {
    {
      std::lock_guard<std::mutex> lock(cache_mutex_);
      if (cache_ok_ && z == cache_z_) {
        std::copy(cache_r_.begin(), cache_r_.end(), out);
        return true;
      }
    }
    const bool ok = residuals(z, out);
    if (ok) {
      std::lock_guard<std::mutex> lock(cache_mutex_);
      cache_z_ = z;
      cache_r_.assign(out, out + num_residuals());
      cache_ok_ = true;
    }
    return ok;
  }

  bool Evaluate(double const* const* parameters, double* res, double** jacobians) const override {
    const std::size_t np = specs_.size();
    const std::vector<double> z(parameters[0], parameters[0] + np);
    if (jacobians == nullptr || jacobians[0] == nullptr) return cached_residuals(z, res);
    const std::size_t nr = static_cast<std::size_t>(num_residuals());
    {
      // Ceres may ask for the Jacobian at the same point twice (its line
      // search along the bounds' projected path): each costs np simulations.
      std::lock_guard<std::mutex> lock(cache_mutex_);
      if (jac_ok_ && z == jac_z_) {
        std::copy(jac_r_.begin(), jac_r_.end(), res);
        std::copy(jac_J_.begin(), jac_J_.end(), jacobians[0]);
        return true;
      }
    }
    std::vector<std::vector<double>> cols(np, std::vector<double>(nr));
    std::vector<double> steps(np);
    std::vector<char> ok(np + 1, 0);
    parallel_for(np + 1, opt_.threads, [&](std::size_t j) {
      if (j == np) {
        ok[j] = cached_residuals(z, res);
        return;
      }
      std::vector<double> zp = z;
      // Step away from an upper bound.
      double h = opt_.fd_step;
      if (zp[j] + h > specs_[j].z_hi) h = -h;
      zp[j] += h;
      steps[j] = h;
      ok[j] = residuals(zp, cols[j].data());
    });
    for (char o : ok)
      if (!o) return false;
    double* J = jacobians[0];
    for (std::size_t i = 0; i < nr; ++i)
      for (std::size_t j = 0; j < np; ++j) J[i * np + j] = (cols[j][i] - res[i]) / steps[j];
    std::lock_guard<std::mutex> lock(cache_mutex_);
    jac_z_ = z;
    jac_r_.assign(res, res + nr);
    jac_J_.assign(J, J + nr * np);
    jac_ok_ = true;
    return true;
  }

 private:
  const config::Params& base_;
  const Extension& ext_;
  const FitData& data_;
  const FitOptions& opt_;
  std::atomic<long>& sims_;
  std::vector<ParamSpec> specs_;
  mutable std::mutex cache_mutex_;
  mutable bool cache_ok_ = false;
  mutable std::vector<double> cache_z_, cache_r_;
  mutable bool jac_ok_ = false;
  mutable std::vector<double> jac_z_, jac_r_, jac_J_;
};

/// FitResult::std_errors at fr.z.
std::vector<double> standard_errors(SimulationCost& cost, const Extension& ext, const FitResult& fr,
                                    const FitOptions& opt) {
  const std::size_t np = fr.z.size();
  const std::size_t nr = static_cast<std::size_t>(cost.num_residuals());
  std::vector<double> se(np, std::numeric_limits<double>::infinity());
  if (np == 0 || nr <= np) return se;
  std::vector<double> res(nr), J(nr * np);
  const double* params[] = {fr.z.data()};
  double* jacobians[] = {J.data()};
  if (!cost.Evaluate(params, res.data(), jacobians)) return se;
  const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> Jm(
      J.data(), static_cast<Eigen::Index>(nr), static_cast<Eigen::Index>(np));
  const Eigen::MatrixXd H = Jm.transpose() * Jm;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(H);
  if (es.info() != Eigen::Success) return se;
  const double s2 = fr.train_cost / static_cast<double>(nr - np);
  const Eigen::VectorXd& lam = es.eigenvalues();
  const Eigen::MatrixXd& V = es.eigenvectors();
  const double lam_max = lam.maxCoeff();
  for (std::size_t j = 0; j < np; ++j) {
    const auto jj = static_cast<Eigen::Index>(j);
    double var = 0;
    bool determined = lam_max > 0;
    for (Eigen::Index k = 0; k < lam.size() && determined; ++k) {
      const double w = V(jj, k) * V(jj, k);
      // A direction the data do not see (relative eigenvalue at the level
      // of the forward differences' rounding) that this value takes part in.
      if (lam(k) <= 1e-12 * lam_max) determined = w < 1e-6;
      else var += w / lam(k);
    }
    if (!determined) continue;
    // Delta method: d value / d z by a forward difference of the map.
    std::vector<double> zp = fr.z;
    zp[j] += opt.fd_step;
    const double dv = (ext.values(zp)[j] - fr.values[j]) / opt.fd_step;
    se[j] = std::abs(dv) * std::sqrt(s2 * var);
  }
  return se;
}

}  // namespace

FitResult fit_extension(const config::Params& base_in, const Extension& ext, const FitData& data,
                        const std::vector<std::vector<double>>& starts_in, const FitOptions& opt) {
  config::Params base = base_in;
  if (opt.rtol > 0) base.simulation.rtol = std::max(base.simulation.rtol, opt.rtol);
  const auto specs = ext.specs();
  const std::size_t np = specs.size();
  std::atomic<long> sims{0};
  SimulationCost cost(base, ext, data, opt, sims);
  const std::size_t nr = static_cast<std::size_t>(cost.num_residuals());

  std::vector<std::vector<double>> starts = starts_in;
  if (starts.empty()) starts.push_back(std::vector<double>(np, 0.0));
  for (auto& s : starts) {
    if (s.size() != np) throw std::invalid_argument("fit_extension(): a start has the wrong size");
    for (std::size_t j = 0; j < np; ++j) s[j] = std::clamp(s[j], specs[j].z_lo, specs[j].z_hi);
  }
  // Scan the starts (in parallel), keep the best.
  std::vector<double> start_cost(starts.size(), std::numeric_limits<double>::infinity());
  parallel_for(starts.size(), opt.threads, [&](std::size_t i) {
    std::vector<double> r(nr);
    if (!cost.residuals(starts[i], r.data())) return;
    double s = 0;
    for (double v : r) s += v * v;
    start_cost[i] = s;
  });
  std::size_t best = 0;
  for (std::size_t i = 1; i < starts.size(); ++i)
    if (start_cost[i] < start_cost[best]) best = i;

  FitResult fr;
  fr.z = starts[best];
  if (!std::isfinite(start_cost[best])) {
    fr.message = "every start failed to simulate";
    fr.simulations = sims;
    return fr;
  }
  fr.ok = true;
  fr.train_cost = start_cost[best];
  if (np > 0) {
    ceres::Problem::Options po;
    po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(po);
    std::vector<double> z = fr.z;
    problem.AddResidualBlock(&cost, nullptr, z.data());
    for (std::size_t j = 0; j < np; ++j) {
      problem.SetParameterLowerBound(z.data(), static_cast<int>(j), specs[j].z_lo);
      problem.SetParameterUpperBound(z.data(), static_cast<int>(j), specs[j].z_hi);
    }
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_QR;
    so.max_num_iterations = opt.max_iterations;
    so.function_tolerance = opt.function_tolerance;
    so.parameter_tolerance = opt.parameter_tolerance;
    so.gradient_tolerance = 1e-10;
    so.logging_type = ceres::SILENT;
    so.minimizer_progress_to_stdout = false;
    so.num_threads = 1;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    fr.iterations = static_cast<int>(summary.iterations.size());
    // Ceres' cost is half the sum of squares.
    if (summary.IsSolutionUsable() && 2 * summary.final_cost <= fr.train_cost) {
      fr.z = z;
      fr.train_cost = 2 * summary.final_cost;
    }
    fr.message = summary.BriefReport();
    if (std::getenv("QCAR_DIAGNOSE_DEBUG")) std::fprintf(stderr, "fit: %s\n", fr.message.c_str());
  }
  fr.values = ext.values(fr.z);
  fr.std_errors = standard_errors(cost, ext, fr, opt);
  fr.simulations = sims;
  return fr;
}

}  // namespace qcar::diagnose
