// CVODE and ARKODE behind one interface (integrator.h).
#include "integrator.h"

#include <arkode/arkode_erkstep.h>
#include <cvode/cvode.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <algorithm>
#include <cstdlib>
#include <stdexcept>

namespace qcar::plant::detail {

namespace {

using Check = std::function<void(int, const std::string&, const std::string&)>;

/// ok(flag, "CVodeInit"): a negative SUNDIALS flag becomes the caller's
/// error (Check), with the library's name of the flag (which it mallocs).
class FlagCheck {
 public:
  FlagCheck(Check check, char* (*name)(long)) : check_(std::move(check)), name_(name) {}
  void operator()(int flag, const char* what) const {
    if (flag >= 0) return;
    char* s = name_(flag);
    const std::string name = s ? s : "unknown flag";
    std::free(s);
    check_(flag, what, name);
  }

 private:
  Check check_;
  char* (*name_)(long);
};

constexpr long kMaxSteps = 200000;  ///< per evolve call: one control period needs a few
constexpr int kMaxRoots = 8;

// ---------------------------------------------------------------- CVODE --
class Cvode final : public Integrator {
 public:
  Cvode(const Settings& s, const Callbacks& cb, SUNContext ctx, N_Vector y0, N_Vector atol, Check check)
      : ok(std::move(check), &CVodeGetReturnFlagName) {
    mem_ = CVodeCreate(s.method == "adams" ? CV_ADAMS : CV_BDF, ctx);
    if (!mem_) throw std::runtime_error("Rig(): CVodeCreate(" + s.method + ") failed");
    ok(CVodeSetErrHandlerFn(mem_, cb.err, cb.user), "CVodeSetErrHandlerFn");
    ok(CVodeInit(mem_, cb.rhs, 0.0, y0), "CVodeInit");
    ok(CVodeSetUserData(mem_, cb.user), "CVodeSetUserData");
    ok(CVodeSVtolerances(mem_, s.rtol, atol), "CVodeSVtolerances");
    const sunindextype n = N_VGetLength(y0);
    A_ = SUNDenseMatrix(n, n, ctx);
    if (!A_) throw std::runtime_error("Rig(): SUNDenseMatrix failed");
    LS_ = SUNLinSol_Dense(y0, A_, ctx);
    if (!LS_) throw std::runtime_error("Rig(): SUNLinSol_Dense failed");
    ok(CVodeSetLinearSolver(mem_, LS_, A_), "CVodeSetLinearSolver");
    ok(CVodeSetJacFn(mem_, cb.jac), "CVodeSetJacFn");
    ok(CVodeSetMaxNumSteps(mem_, kMaxSteps), "CVodeSetMaxNumSteps");
    if (s.max_step > 0) ok(CVodeSetMaxStep(mem_, s.max_step), "CVodeSetMaxStep");
    if (s.roots > 0) {
      ok(CVodeRootInit(mem_, s.roots, cb.root), "CVodeRootInit");
      ok(CVodeSetNoInactiveRootWarn(mem_), "CVodeSetNoInactiveRootWarn");
    }
  }
  ~Cvode() override {
    CVodeFree(&mem_);
    if (LS_) SUNLinSolFree(LS_);
    if (A_) SUNMatDestroy(A_);
  }
  void restart(double t, N_Vector y) override { ok(CVodeReInit(mem_, t, y), "CVodeReInit"); }
  void set_root_directions(int* dir) override {
    ok(CVodeSetRootDirection(mem_, dir), "CVodeSetRootDirection");
  }
  Stop evolve(double t1, N_Vector y, double& t) override {
    ok(CVodeSetStopTime(mem_, t1), "CVodeSetStopTime");
    const int flag = CVode(mem_, t1, y, &t, CV_NORMAL);
    ok(flag, "CVode");
    if (flag != CV_ROOT_RETURN) return Stop::End;
    int found[kMaxRoots] = {};
    ok(CVodeGetRootInfo(mem_, found), "CVodeGetRootInfo");
    return found[0] != 0 ? Stop::Event : Stop::Split;
  }
  IntegratorStats counters() const override {
    IntegratorStats s;
    ok(CVodeGetNumSteps(mem_, &s.steps), "CVodeGetNumSteps");
    ok(CVodeGetNumRhsEvals(mem_, &s.rhs_evals), "CVodeGetNumRhsEvals");
    ok(CVodeGetNumJacEvals(mem_, &s.jac_evals), "CVodeGetNumJacEvals");
    ok(CVodeGetNumErrTestFails(mem_, &s.error_test_failures), "CVodeGetNumErrTestFails");
    ok(CVodeGetNumNonlinSolvIters(mem_, &s.nonlinear_iterations), "CVodeGetNumNonlinSolvIters");
    return s;
  }

 private:
  FlagCheck ok;
  void* mem_ = nullptr;
  SUNMatrix A_ = nullptr;
  SUNLinearSolver LS_ = nullptr;
};

// ------------------------------------------------------- ARKODE ERKStep --
class Erk final : public Integrator {
 public:
  Erk(const Settings& s, const Callbacks& cb, SUNContext ctx, N_Vector y0, N_Vector atol, Check check)
      : ok(std::move(check), &ERKStepGetReturnFlagName) {
    mem_ = ERKStepCreate(cb.rhs, 0.0, y0, ctx);
    if (!mem_) throw std::runtime_error("Rig(): ERKStepCreate failed");
    ok(ERKStepSetErrHandlerFn(mem_, cb.err, cb.user), "ERKStepSetErrHandlerFn");
    ok(ERKStepSetUserData(mem_, cb.user), "ERKStepSetUserData");
    ok(ERKStepSVtolerances(mem_, s.rtol, atol), "ERKStepSVtolerances");
    // Cash and Karp's 6-stage 5(4) pair. On the benchmark roads (ISO classes
    // C-E, the step) it was the fastest of ARKODE's pairs for 1e-6 m of a
    // tight run: faster than Dormand-Prince 7(4,5), Verner 8(5,6) and
    // Fehlberg 13(7,8), and with the stick/slip events of the tight run.
    ok(ERKStepSetTableNum(mem_, ARKODE_CASH_KARP_6_4_5), "ERKStepSetTableNum");
    ok(ERKStepSetMaxNumSteps(mem_, kMaxSteps), "ERKStepSetMaxNumSteps");
    if (s.max_step > 0) ok(ERKStepSetMaxStep(mem_, s.max_step), "ERKStepSetMaxStep");
    y_exact_ = N_VClone(y0);
    if (!y_exact_) throw std::runtime_error("Rig(): N_VClone failed");
    if (s.roots > 0) {
      root_ = cb.root;
      roots_ = s.roots;
      ok(ERKStepRootInit(mem_, s.roots, cb.root), "ERKStepRootInit");
      ok(ERKStepSetNoInactiveRootWarn(mem_), "ERKStepSetNoInactiveRootWarn");
    }
  }
  ~Erk() override {
    ERKStepFree(&mem_);
    if (y_exact_) N_VDestroy(y_exact_);
  }
  void restart(double t, N_Vector y) override {
    since_ = raw();  // ERKStepReset keeps its counters; CVodeReInit zeroes them
    ok(ERKStepReset(mem_, t, y), "ERKStepReset");
    exact(t, y);
  }
  void set_root_directions(int* dir) override {
    std::copy(dir, dir + roots_, dir_);
    ok(ERKStepSetRootDirection(mem_, dir_), "ERKStepSetRootDirection");
  }
  Stop evolve(double t1, N_Vector y, double& t) override {
    ok(ERKStepSetStopTime(mem_, t1), "ERKStepSetStopTime");
    const int flag = ERKStepEvolve(mem_, t1, y, &t, ARK_NORMAL);
    ok(flag, "ERKStepEvolve");
    if (flag != ARK_ROOT_RETURN) {
      exact(t, y);  // a step ended at t1: y is the method's own solution
      return Stop::End;
    }
    int found[kMaxRoots] = {};
    ok(ERKStepGetRootInfo(mem_, found), "ERKStepGetRootInfo");
    if (found[0] == 0) return Stop::Split;  // ARKODE goes on from its own step
    // ARKODE returns the state at a root from its cubic Hermite interpolant,
    // a few orders less accurate than the steps themselves (CVODE's
    // Nordsieck history is of the method's order): each stick/slip event
    // would then start from a state off by ~1e-7 m. Integrate again from
    // the last state a step ended on to the root's time, with steps that
    // end there exactly, roots off.
    const double troot = t;
    ok(ERKStepReset(mem_, t_exact_, y_exact_), "ERKStepReset");
    ok(ERKStepRootInit(mem_, 0, nullptr), "ERKStepRootInit");
    ok(ERKStepSetStopTime(mem_, troot), "ERKStepSetStopTime");
    ok(ERKStepEvolve(mem_, troot, y, &t, ARK_NORMAL), "ERKStepEvolve");
    ok(ERKStepRootInit(mem_, roots_, root_), "ERKStepRootInit");
    ok(ERKStepSetRootDirection(mem_, dir_), "ERKStepSetRootDirection");
    exact(t, y);
    return Stop::Event;
  }
  IntegratorStats counters() const override {
    IntegratorStats s = raw();
    s.steps -= since_.steps;
    s.rhs_evals -= since_.rhs_evals;
    s.error_test_failures -= since_.error_test_failures;
    return s;
  }

 private:
  IntegratorStats raw() const {
    IntegratorStats s;
    ok(ERKStepGetNumSteps(mem_, &s.steps), "ERKStepGetNumSteps");
    ok(ERKStepGetNumRhsEvals(mem_, &s.rhs_evals), "ERKStepGetNumRhsEvals");
    ok(ERKStepGetNumErrTestFails(mem_, &s.error_test_failures), "ERKStepGetNumErrTestFails");
    return s;
  }
  FlagCheck ok;
  void* mem_ = nullptr;
  /// The last state a step ended on (not interpolated), and its time.
  void exact(double t, N_Vector y) {
    t_exact_ = t;
    N_VScale(1.0, y, y_exact_);
  }
  double t_exact_ = 0.0;
  N_Vector y_exact_ = nullptr;
  ARKRootFn root_ = nullptr;
  int roots_ = 0;
  int dir_[kMaxRoots] = {};
  IntegratorStats since_;
};

}  // namespace

std::unique_ptr<Integrator> make_integrator(const Settings& s, const Callbacks& cb, SUNContext ctx,
                                            N_Vector y0, N_Vector atol, Check check) {
  if (s.method == "erk") return std::make_unique<Erk>(s, cb, ctx, y0, atol, std::move(check));
  if (s.method == "bdf" || s.method == "adams")
    return std::make_unique<Cvode>(s, cb, ctx, y0, atol, std::move(check));
  throw std::invalid_argument("Rig(): unknown [simulation] method '" + s.method +
                              "' (expected bdf, adams or erk)");
}

}  // namespace qcar::plant::detail
