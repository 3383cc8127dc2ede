/* qcar control-law SDK: the C ABI a control law built outside qcar
 * implements to be loaded by qcar-controller, `qcar simulate` and replay
 * (`--law plugin:PATH.so [--law-config FILE.toml]`; docs/laws.md).
 *
 * A law is a pure function of what the rig's sensors give, one call per
 * control period:  ua_k = update(measurement_k)  [V], held until the next
 * period (zero-order hold). Its parameters and the control period are given
 * once, at construction (create). No I/O, no clock of its own.
 *
 * The shared library exports one function, QCAR_LAW_ENTRY_SYMBOL, that
 * returns a static qcar_law_api. The loader refuses the library if the
 * symbol is missing or abi_version differs from the loader's
 * QCAR_LAW_ABI_VERSION; a non-finite ua is never applied (the loader
 * substitutes the fallback ua = 0, the valve at null, and counts it).
 *
 * Plain C (C99 and C++): the layout of these structs is the ABI. Any change
 * to them bumps QCAR_LAW_ABI_VERSION. C++ laws use qcar/sdk/law.hpp. */
#ifndef QCAR_SDK_LAW_H
#define QCAR_SDK_LAW_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define QCAR_LAW_ABI_VERSION 1u
#define QCAR_LAW_ENTRY_SYMBOL "qcar_law_entry"

/* What the controller is given each control period (SI units). */
typedef struct qcar_measurement {
  uint64_t seq; /* control period index k */
  double t;     /* sample time t_k [s] */
  double vb;    /* Xb' body velocity [m/s] */
  double vw;    /* Xw' wheel velocity [m/s] */
  double fhyd;  /* Fhyd actuator force [N] */
  double xb;    /* Xb body displacement [m] */
  double xw;    /* Xw wheel displacement [m] */
  double xr;    /* Xr road displacement [m] */
} qcar_measurement;

/* One number of the law's config file (--law-config FILE.toml). */
typedef struct qcar_law_param {
  const char* key;
  double value;
} qcar_law_param;

/* Given once, at construction. Valid only during create(): copy what you keep. */
typedef struct qcar_law_init {
  uint32_t abi_version;  /* QCAR_LAW_ABI_VERSION of the loader */
  double control_period; /* h = 1 / control_rate [s] */
  double voltage_limit;  /* |ua| max, the D/A range [V] */
  /* The linear model of the paper's eq. 35, x' = A x + B ea + Gd Xr',
   * x = [Xb', Xw', Fhyd, Xb - Xw, Xw - Xr]; A row-major. */
  double A[25];
  double B[5];
  /* Rig constants: Mb, Mw [kg], passive spring ks, tyre kt [N/m],
   * cos(alpha) of the actuator's inclination. */
  double body_mass, wheel_mass, spring_stiffness, tyre_stiffness, cos_alpha;
  /* The law config's top-level numbers (none without --law-config). */
  const qcar_law_param* params;
  size_t n_params;
  const char* config_path; /* "" without --law-config */
} qcar_law_init;

typedef struct qcar_law_api {
  uint32_t abi_version; /* must be QCAR_LAW_ABI_VERSION */
  const char* name;     /* short name, shown in status and logs */
  /* Returns the law's state, or NULL with a message in error[error_size]. */
  void* (*create)(const qcar_law_init* init, char* error, size_t error_size);
  /* ua_k [V] for measurement k. */
  double (*update)(void* law, const qcar_measurement* m);
  void (*destroy)(void* law);
} qcar_law_api;

typedef const qcar_law_api* (*qcar_law_entry_fn)(void);

#ifdef __cplusplus
}
#endif

#endif /* QCAR_SDK_LAW_H */
