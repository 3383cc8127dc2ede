#pragma once
// The integrators behind Rig, one interface:
//   CVODE   method = "bdf" | "adams": variable-order multistep, Newton with
//           the dense direct solver and the model's exact Jacobian;
//   ARKODE  method = "erk": ERKStep, the adaptive explicit Runge-Kutta pair
//           of Cash and Karp 6(4,5), no Jacobian, no linear algebra.
// All three locate the stick/slip events with SUNDIALS's root finding and
// never step past the end of the interval (stop time). A restart drops the
// method's history at a discontinuity (a stick/slip transition, a command
// that jumps); a one-step method has no history, which is what makes ERK
// cheap on a rig whose input is held per control period: the command's jump
// at each period boundary costs a multistep method an error-test failure and
// a ramp back up in order and step, and ERK nothing.

#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sundials/sundials_matrix.h>

#include <functional>
#include <memory>
#include <string>

#include "qcar/plant/rig.h"

namespace qcar::plant::detail {

/// The model's callbacks in SUNDIALS's signatures (CVODE and ARKODE agree).
struct Callbacks {
  int (*rhs)(sunrealtype t, N_Vector y, N_Vector ydot, void* user);
  int (*jac)(sunrealtype t, N_Vector y, N_Vector fy, SUNMatrix J, void* user, N_Vector, N_Vector,
             N_Vector);
  int (*root)(sunrealtype t, N_Vector y, sunrealtype* g, void* user);
  void (*err)(int code, const char* module, const char* function, char* msg, void* user);
  void* user;
};

struct Settings {
  std::string method;  ///< bdf | adams | erk
  double rtol;
  double max_step;  ///< 0: the integrator's choice
  int roots;        ///< number of root functions (0: none)
};

/// Why an evolve call stopped.
enum class Stop {
  End,    ///< reached t1
  Event,  ///< root function 0 crossed: a stick/slip transition
  Split,  ///< another root function crossed: stopped there, nothing to do
};

class Integrator {
 public:
  virtual ~Integrator() = default;
  /// Starts afresh at (t, y): no history is kept across this point.
  virtual void restart(double t, N_Vector y) = 0;
  /// Per root function +1 / -1 / 0: which crossings stop the integration.
  virtual void set_root_directions(int* dir) = 0;
  /// Integrates from the current time towards t1 (never past it); `t` is
  /// where it stopped and `y` the state there.
  virtual Stop evolve(double t1, N_Vector y, double& t) = 0;
  /// Counters since the last restart.
  virtual IntegratorStats counters() const = 0;
};

/// The integrator named by settings.method; `atol` per component, `check`
/// turns a negative SUNDIALS flag into an exception naming `what`.
std::unique_ptr<Integrator> make_integrator(
    const Settings& settings, const Callbacks& cb, SUNContext ctx, N_Vector y0, N_Vector atol,
    std::function<void(int flag, const std::string& what, const std::string& flag_name)> check);

}  // namespace qcar::plant::detail
