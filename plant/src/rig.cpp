// Rig: the RigModel integrated with CVODE (BDF or Adams, Newton, dense
// direct solver, exact Jacobian) or ARKODE's explicit Runge-Kutta (ERKStep;
// see integrator.h), with the stick/slip events of the body bearings located
// by SUNDIALS's root finding.

#include "qcar/plant/rig.h"

#include <fmt/format.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <vector>
#include <limits>
#include <optional>
#include <stdexcept>

#include "exact_linear.h"
#include "integrator.h"
#include "qcar/plant/friction.h"
#include "qcar/plant/rig_model.h"

namespace qcar::plant {

std::string to_string(Mode m) { return m == Mode::Active ? "active" : "passive"; }

Mode mode_from_string(const std::string& s) {
  if (s == "passive") return Mode::Passive;
  if (s == "active") return Mode::Active;
  throw std::invalid_argument("mode_from_string(): unknown mode '" + s +
                              "' (expected passive or active)");
}

namespace {

// RAII owners of the SUNDIALS objects.
struct ContextDeleter {
  void operator()(SUNContext c) const { SUNContext_Free(&c); }
};
struct VectorDeleter {
  void operator()(N_Vector v) const { N_VDestroy(v); }
};
using ContextPtr = std::unique_ptr<std::remove_pointer_t<SUNContext>, ContextDeleter>;
using VectorPtr = std::unique_ptr<std::remove_pointer_t<N_Vector>, VectorDeleter>;

/// A displacement sample for the sensor_delay history (Hermite in between).
struct Sample {
  double t, xr, vr, xb, vb, xw, vw;
};

/// A FIFO on one vector: pop_front moves a start index, and the dead front
/// is dropped in place (no allocation) when the storage is full. Once the
/// capacity has grown to the window the sensors look back over, pushing and
/// popping allocate nothing (a std::deque allocates a node every few pushes:
/// the control period must not allocate).
class SampleWindow {
 public:
  void push_back(const Sample& s) {
    if (head_ > 0 && v_.size() == v_.capacity()) {
      v_.erase(v_.begin(), v_.begin() + static_cast<std::ptrdiff_t>(head_));
      head_ = 0;
    }
    v_.push_back(s);
  }
  void pop_front() { ++head_; }
  void clear() {
    v_.clear();
    head_ = 0;
  }
  std::size_t size() const { return v_.size() - head_; }
  const Sample& operator[](std::size_t i) const { return v_[head_ + i]; }
  const Sample& front() const { return v_[head_]; }
  std::vector<Sample>::const_iterator begin() const { return v_.begin() + static_cast<std::ptrdiff_t>(head_); }
  std::vector<Sample>::const_iterator end() const { return v_.end(); }

 private:
  std::vector<Sample> v_;
  std::size_t head_ = 0;
};

double hermite(double t, double t0, double t1, double y0, double d0, double y1, double d1) {
  return Hermite{t0, t1, y0, y1, d0, d1}.value(t);
}

}  // namespace

struct Rig::Impl {
  config::Params params;
  Mode mode;
  RigModel model;
  int n;

  // Declaration order = reverse destruction order: the integrator goes first.
  ContextPtr ctx;
  VectorPtr y;
  VectorPtr atol;
  std::unique_ptr<detail::Integrator> integ;

  RigInputs in;
  Phase phase;
  State state;
  IntegratorStats base;  ///< counters of finished integrator runs (before a restart)
  long events = 0;
  SampleWindow history;
  std::string last_error;
  /// The exact discrete-time solution, for a linear rig (exact_linear.h).
  std::optional<detail::ExactLinear> exact;
  long exact_steps = 0;
  static constexpr int kMaxEventsWithoutProgress = 64;
  static constexpr double kMinPhase = 1e-9;  ///< [s] a stick/slip phase shorter than this makes no progress
  double last_event_t = -std::numeric_limits<double>::infinity();
  int events_here = 0;

  Impl(const config::Params& p, Mode m) : params(p), mode(m), model(p, m), n(model.size()) {
    if (p.simulation.exact_linear && model.is_linear()) exact.emplace(model);
  }

  /// A SUNDIALS failure as an exception naming the call, the flag and the
  /// library's own message.
  void fail(const std::string& what, const std::string& flag) const {
    throw std::runtime_error(fmt::format("Rig({}): {} failed: {}{}", to_string(mode), what, flag,
                                         last_error.empty() ? "" : " - " + last_error));
  }

  double* ydata() const { return N_VGetArrayPointer(y.get()); }

  // SUNDIALS callbacks: never throw; non-finite values are a recoverable error.
  static int rhs_cb(sunrealtype t, N_Vector yv, N_Vector ydot, void* user) {
    auto* self = static_cast<Impl*>(user);
    const double* yy = N_VGetArrayPointer(yv);
    double* f = N_VGetArrayPointer(ydot);
    self->model.rhs(t, yy, self->in, self->phase, f);
    for (int i = 0; i < self->n; ++i)
      if (!std::isfinite(f[i])) return 1;
    return 0;
  }
  static int jac_cb(sunrealtype t, N_Vector yv, N_Vector /*fy*/, SUNMatrix J, void* user,
                    N_Vector, N_Vector, N_Vector) {
    auto* self = static_cast<Impl*>(user);
    double* Jd = SUNDenseMatrix_Data(J);  // column-major, leading dimension n
    self->model.jacobian(t, N_VGetArrayPointer(yv), self->in, self->phase, Jd);
    for (int i = 0; i < self->n * self->n; ++i)
      if (!std::isfinite(Jd[i])) return 1;
    return 0;
  }
  static int root_cb(sunrealtype t, N_Vector yv, sunrealtype* g, void* user) {
    auto* self = static_cast<Impl*>(user);
    self->model.roots(t, N_VGetArrayPointer(yv), self->in, self->phase, g);
    for (int i = 0; i < RigModel::kRoots; ++i)
      if (!std::isfinite(g[i])) return -1;
    return 0;
  }
  static void err_cb(int code, const char* module, const char* function, char* msg, void* user) {
    auto* self = static_cast<Impl*>(user);
    if (code < 0) self->last_error = fmt::format("{}::{}: {}", module, function, msg);
  }

  /// z = sum_j c[j] X[j] (z may be X[0]): N_VLinearCombination for a short state.
  static int small_linear_combination(int nvec, sunrealtype* c, N_Vector* X, N_Vector z) {
    const sunindextype len = NV_LENGTH_S(z);
    sunrealtype* zd = NV_DATA_S(z);
    sunrealtype* xd[16];
    if (nvec < 1) return -1;
    if (nvec > 16) return N_VLinearCombination_Serial(nvec, c, X, z);
    for (int j = 0; j < nvec; ++j) xd[j] = NV_DATA_S(X[j]);
    for (sunindextype i = 0; i < len; ++i) {
      sunrealtype acc = c[0] * xd[0][i];
      for (int j = 1; j < nvec; ++j) acc += c[j] * xd[j][i];
      zd[i] = acc;  // element i of every X[j] is read before it is written (z == X[0] allowed)
    }
    return 0;
  }

  void setup() {
    SUNContext c = nullptr;
    if (SUNContext_Create(nullptr, &c) != 0 || c == nullptr)
      throw std::runtime_error("Rig(): SUNContext_Create failed");
    ctx.reset(c);
    y.reset(N_VNew_Serial(n, ctx.get()));
    atol.reset(N_VNew_Serial(n, ctx.get()));
    if (!y || !atol) throw std::runtime_error("Rig(): N_VNew_Serial failed");
    // Fused vector operations (one pass for a linear combination of many
    // vectors, instead of a chain of pairwise sums): the integrators' vectors
    // are cloned from y, so they inherit it. On a state of a few components
    // the per-call overhead is what a step costs.
    if (N_VEnableFusedOps_Serial(y.get(), SUNTRUE) != 0)
      throw std::runtime_error("Rig(): N_VEnableFusedOps_Serial failed");
    // ... and the linear combination itself as one loop over the state
    // with the vectors innermost: SUNDIALS's serial kernel makes a pass over
    // the state per vector with special cases first, which on 4-7 states
    // took 30 % of an active run with friction (perf, plant_bench).
    y->ops->nvlinearcombination = small_linear_combination;
    const auto eq = model.equilibrium(0.0);
    const auto at = model.abs_tolerances();
    std::copy(eq.begin(), eq.end(), ydata());
    std::copy(at.begin(), at.end(), N_VGetArrayPointer(atol.get()));
    // The integrator is made by reset(), which the constructor calls next.
  }

  /// A new integrator: nothing of a previous run (step size, error history)
  /// carries over, so a reset rig repeats its run bit for bit.
  void make_integrator() {
    const detail::Settings settings{params.simulation.method, params.simulation.rtol,
                                    params.simulation.max_step,
                                    model.has_friction() ? RigModel::kRoots : 0};
    const detail::Callbacks cb{&Impl::rhs_cb, &Impl::jac_cb, &Impl::root_cb, &Impl::err_cb, this};
    integ.reset();
    integ = detail::make_integrator(settings, cb, ctx.get(), y.get(), atol.get(),
                                    [this](int, const std::string& what, const std::string& flag) {
                                      fail(what, flag);
                                    });
  }

  /// Adds the counters of the current integrator run to `base` (before a restart).
  void bank_counters() {
    const auto s = current_counters();
    base.steps += s.steps;
    base.rhs_evals += s.rhs_evals;
    base.jac_evals += s.jac_evals;
    base.error_test_failures += s.error_test_failures;
    base.nonlinear_iterations += s.nonlinear_iterations;
  }
  IntegratorStats current_counters() const { return integ->counters(); }

  void restart(double t) {
    bank_counters();
    ++base.restarts;
    start_at(t);
  }

  /// The integrator from (t, y) afresh, watching the current phase's root.
  void start_at(double t) {
    integ->restart(t, y.get());
    if (model.has_friction()) {
      int dir[RigModel::kRoots];
      RigModel::root_directions(phase, dir);
      integ->set_root_directions(dir);
    }
  }

  /// A stick/slip transition located at t: switch the phase and restart.
  void on_event(double t) {
    double* yy = ydata();
    const int vb = model.body_index() + 1;
    yy[vb] = 0.0;  // the event is at Xb' = 0 (within the root tolerance)
    const auto o = model.outputs(t, yy, in, phase);
    const auto& fr = params.friction;
    // The force that would drive the body slipping up / down from Xb' = 0
    // against the slipping friction (> 0: that slip is consistent). A slip
    // needs more than the force resolution: a body whose drive is at the
    // level of rounding stays held, instead of alternating phases of zero
    // length (stick/slip chatter) where the applied force sits at breakaway.
    const double eps = params.simulation.stick_force_resolution;
    const double push_up = o.net_up, push_down = -o.net_down;
    const int best = push_up >= push_down ? 1 : -1;
    if (phase.stuck) {
      // Breakaway: the root function found |F_applied| above the breakaway
      // force and a direction whose push exceeds twice the resolution.
      phase.stuck = false;
      phase.direction = best;
    } else if (friction::holds(fr, o.f_applied)) {
      phase.stuck = true;  // the body stops and the bearing holds it
    } else if (std::max(push_up, push_down) > eps) {
      phase.direction = best;  // velocity reversal (or continued slip) without sticking
    } else {
      phase.stuck = true;  // no direction can slip: the friction holds the body
    }
    // A slip starts with the smallest velocity the integrator resolves (its
    // absolute tolerance on Xb') in its direction, so that the slip's root
    // function s Xb' starts positive: from exactly 0 the integrator could take the
    // rounding of the first step for the end of the slip, again and again.
    if (!phase.stuck) yy[vb] = phase.direction * N_VGetArrayPointer(atol.get())[vb];
    ++events;
    // Transitions that keep coming without letting time advance (phases
    // shorter than kMinPhase) would loop for ever: fail instead.
    if (t - last_event_t > kMinPhase) {
      events_here = 0;
    } else if (++events_here > kMaxEventsWithoutProgress) {
      throw std::runtime_error(fmt::format(
          "Rig::advance({}): {} stick/slip transitions within {} s at t = {:.12g} s "
          "(applied force {:.6g} N, breakaway {:.6g} N): the friction chatters",
          to_string(mode), events_here, kMinPhase * events_here, t, o.f_applied, fr.breakaway_force));
    }
    last_event_t = t;
    restart(t);
  }

  void fill_state(double t) {
    const double* yy = ydata();
    const int b = model.body_index();
    const auto o = model.outputs(t, yy, in, phase);
    State& s = state;
    s.t = t;
    s.xb = yy[b + 0];
    s.vb = yy[b + 1];
    s.xw = yy[b + 2];
    s.vw = o.vw;
    s.xr = in.xr.value(t);
    if (mode == Mode::Active) {
      s.xs = in.spool.analytic ? in.spool.value(t) : yy[0];
      s.p1 = yy[1];
      s.p2 = yy[2];
      s.ua = o.ua;
    } else {
      s.xs = s.p1 = s.p2 = s.ua = 0.0;
    }
    s.fhyd = o.fhyd;
    s.fsusp = o.fsusp;
    s.ffric = o.ffric;
    s.ab = o.ab;
    s.aw = o.aw;
    s.stuck = phase.stuck;
  }

  void record(double vr) {
    history.push_back({state.t, state.xr, vr, state.xb, state.vb, state.xw, state.vw});
    // Keep what the delayed sensors can still ask for.
    const auto& e = params.effects;
    const double keep_from = state.t - e.sensor_delay - std::max(e.sensor_delay_xb, e.sensor_delay_xw);
    while (history.size() >= 2 && history[1].t <= keep_from) history.pop_front();
  }

  void reset(double t0, double xr0) {
    const auto eq = model.equilibrium(xr0);
    std::copy(eq.begin(), eq.end(), ydata());
    in.xr = Hermite::hold(t0, t0, xr0);
    in.ua = Hermite::hold(t0, t0, 0.0);
    // At rest the valve is at null: the held-command spool formula from xs = 0.
    in.spool = Spool{mode == Mode::Active, t0, 0.0, 0.0, model.spool_time_constant()};
    phase = Phase{};
    if (model.has_friction()) {
      const auto o = model.outputs(t0, ydata(), in, phase);
      phase.stuck = friction::holds(params.friction, o.f_applied);  // at rest: held
    }
    make_integrator();
    start_at(t0);
    base = IntegratorStats{};
    events = 0;
    last_event_t = -std::numeric_limits<double>::infinity();
    events_here = 0;
    exact_steps = 0;
    last_error.clear();
    fill_state(t0);
    history.clear();
    record(0.0);
  }

  /// `held`: ua is a command held over the interval (its y0); else a smooth
  /// input (a measured command), whose eq. 15 is integrated - unless it is
  /// constant over the interval, where the exact held form is the same input.
  void advance(const Hermite& xr, const Hermite& ua, bool held) {
    const double t0 = state.t;
    const double t1 = xr.t1;
    if (!(t1 > t0))
      throw std::invalid_argument(fmt::format(
          "Rig::advance(): end time {} s must be after the current time {} s", t1, t0));
    if (mode == Mode::Active && ua.t1 != t1)
      throw std::invalid_argument(fmt::format(
          "Rig::advance(): ua interval ends at {} s, road interval at {} s", ua.t1, t1));
    if (exact) {
      // Linear rig: its exact solution over the interval (exact_linear.h).
      in.xr = xr;
      in.ua = ua;
      if (!exact->advance(ydata(), xr))
        throw std::runtime_error(fmt::format(
            "Rig::advance({}): the exact linear solution from {:.9g} s to {:.9g} s is not "
            "finite (road input xr = {} .. {}, slopes {} .. {})",
            to_string(mode), t0, t1, xr.y0, xr.y1, xr.d0, xr.d1));
      ++exact_steps;
      fill_state(t1);
      record(xr.slope(t1));
      return;
    }
    bool restart_here = false;
    if (mode == Mode::Active) {
      // Zero-order hold: eq. 15 solved exactly (Spool), so a command that
      // jumps at t0 needs no restart. A smooth command: eq. 15 integrated,
      // and one that is not C1 with the previous interval makes the
      // right-hand side jump at t0, where the integrator's history is not
      // valid: restart there. Switching between the two forms changes
      // y[0]'s equation: restart, with y[0] at the spool's position.
      held = held || (ua.y0 == ua.y1 && ua.d0 == 0.0 && ua.d1 == 0.0);
      const double xs0 = state.xs;  // spool position at t0, whichever form gave it
      const bool switched = held != in.spool.analytic;
      if (switched) ydata()[0] = xs0;
      restart_here = switched ||
                     (!held && (ua.value(t0) != in.ua.value(t0) || ua.slope(t0) != in.ua.slope(t0)));
      if (held)
        in.spool = Spool{true, t0, xs0, model.spool_target(ua.y0), model.spool_time_constant()};
      else
        in.spool.analytic = false;
    }
    in.xr = xr;
    in.ua = ua;
    if (restart_here) restart(t0);
    double t = t0;
    while (t < t1) {
      // The input changes at t1 (next control period): never step past it.
      last_error.clear();
      detail::Stop stop = detail::Stop::End;
      try {
        stop = integ->evolve(t1, y.get(), t);
      } catch (const std::runtime_error& e) {
        throw std::runtime_error(fmt::format("Rig::advance({}): at t = {:.9g} s integrating to {:.9g} s: {}",
                                             to_string(mode), t, t1, e.what()));
      }
      if (stop == detail::Stop::Event) on_event(t);
    }
    fill_state(t1);
    record(xr.slope(t1));
  }

  Sensors sensors() const {
    Sensors m;
    const State& s = state;
    m.t = s.t;
    double xr = s.xr, xb = s.xb, xw = s.xw;
    const auto& e = params.effects;
    const double d = e.sensor_delay;
    if (d > 0) {
      // sensor_delay effect: displacements as they were at t - d.
      const double td = s.t - d;
      if (td <= history.front().t) {
        xr = history.front().xr;
        xb = history.front().xb;
        xw = history.front().xw;
      } else {
        auto it = std::lower_bound(history.begin(), history.end(), td,
                                   [](const Sample& a, double tt) { return a.t < tt; });
        const Sample& h1 = *it;
        const Sample& h0 = *(it - 1);
        xr = hermite(td, h0.t, h1.t, h0.xr, h0.vr, h1.xr, h1.vr);
        xb = hermite(td, h0.t, h1.t, h0.xb, h0.vb, h1.xb, h1.vb);
        xw = hermite(td, h0.t, h1.t, h0.xw, h0.vw, h1.xw, h1.vw);
      }
    }
    // sensor_delay_xb / _xw effects: one transducer later still.
    auto delayed = [&](double extra, bool body) {
      const double td = s.t - d - extra;
      if (td <= history.front().t) return body ? history.front().xb : history.front().xw;
      auto it = std::lower_bound(history.begin(), history.end(), td,
                                 [](const Sample& a, double tt) { return a.t < tt; });
      const Sample& h1 = *it;
      const Sample& h0 = *(it - 1);
      return body ? hermite(td, h0.t, h1.t, h0.xb, h0.vb, h1.xb, h1.vb)
                  : hermite(td, h0.t, h1.t, h0.xw, h0.vw, h1.xw, h1.vw);
    };
    if (e.sensor_delay_xb > 0) xb = delayed(e.sensor_delay_xb, true);
    if (e.sensor_delay_xw > 0) xw = delayed(e.sensor_delay_xw, false);
    const auto& g = params.effects.sensor_gain;  // sensor_gain effect
    m.xr = g[0] * xr;
    m.xb = g[1] * xb;
    m.xw = g[2] * xw;
    m.vb = s.vb;
    m.vw = s.vw;
    m.fhyd = s.fhyd;
    m.p1 = s.p1;
    m.p2 = s.p2;
    m.ab = s.ab;
    m.xs = s.xs;
    return m;
  }
};

Rig::Rig(const config::Params& params, Mode mode) : impl_(std::make_unique<Impl>(params, mode)) {
  impl_->setup();
  impl_->reset(0.0, 0.0);
}
Rig::~Rig() = default;
Rig::Rig(Rig&&) noexcept = default;
Rig& Rig::operator=(Rig&&) noexcept = default;

void Rig::reset(double t0, double xr0) { impl_->reset(t0, xr0); }
void Rig::advance(const Hermite& xr, const Hermite& ua) { impl_->advance(xr, ua, false); }
void Rig::advance(const Hermite& xr, double ua) { impl_->advance(xr, Hermite::hold(xr.t0, xr.t1, ua), true); }
const State& Rig::state() const { return impl_->state; }
Sensors Rig::sensors() const { return impl_->sensors(); }
Mode Rig::mode() const { return impl_->mode; }
const config::Params& Rig::params() const { return impl_->params; }

IntegratorStats Rig::stats() const {
  IntegratorStats s = impl_->current_counters();
  s.steps += impl_->base.steps;
  s.rhs_evals += impl_->base.rhs_evals;
  s.jac_evals += impl_->base.jac_evals;
  s.error_test_failures += impl_->base.error_test_failures;
  s.nonlinear_iterations += impl_->base.nonlinear_iterations;
  s.restarts = impl_->base.restarts;
  s.steps += impl_->exact_steps;  // one exact step per interval on a linear rig
  s.root_events = impl_->events;
  return s;
}

}  // namespace qcar::plant
