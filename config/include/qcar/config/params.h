#pragma once
// qcar parameter set: the symbol table of the model, with units.
//
// One struct per section of config/rig-parameters.toml (same names). The
// values of the reference set live in that file only; nothing here has a
// default value, so a parameter can never silently come from code.
//
// Symbols follow the paper (Al-Zughaibi et al., "Design and Investigation of
// PA Controller for Driving Nonlinear Electro Hydraulic Actuator with New
// Active Suspension System Model") and docs/model-conventions.md.

#include <array>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace qcar::config {

/// [passive] Body, wheel, passive units and tyre (eqs. 7-8).
struct Passive {
  double body_mass;           ///< Mb [kg]
  double wheel_mass;          ///< Mw [kg]
  double tyre_mass;           ///< Mr [kg] (not added to Mw by default, convention 3)
  double spring_stiffness;    ///< ks [N/m]
  double damper_coefficient;  ///< bd [N s/m]
  double damper_free_length;  ///< Ld [m]
  double passive_unit_angle;  ///< theta [deg]
  double tyre_stiffness;      ///< kt [N/m]
  double tyre_damping;        ///< bt [N s/m]
};

/// [actuator] Hydraulic actuator (eqs. 18-25).
struct Actuator {
  double angle;               ///< alpha [deg] inclination from vertical
  double area;                ///< Ac [m^2]
  double viscous_damping;     ///< Bva [N s/m]
  double chamber_volume;      ///< V [m^3] per chamber incl. hose
  double bulk_modulus;        ///< beta_e [Pa]
  double leakage_resistance;  ///< Ria [Pa s/m^3] cross-port
  double supply_pressure;     ///< Psa [Pa]
};

/// [servovalve] Servovalve and converters (eqs. 15-17, 26-27, 36).
struct Servovalve {
  double time_constant;       ///< tau_a [s]
  double spool_gain;          ///< ka [m/V]
  double flow_constant;       ///< Kfa [m^2/(s sqrt(Pa))]
  double voltage_limit;       ///< |ua| max [V]
  double da_gain;             ///< G [-]
  double forward_gain;        ///< P [-]
  double ad_gain;             ///< N [-]
  std::array<double, 5> transducer_gains;  ///< diag K2 for [Xb', Xw', Fhyd, Xb-Xw, Xw-Xr]
};

enum class FrictionModel { None, Simple, General, Stribeck };

/// [friction] Body-bearing friction (eqs. 9-10 and a standard Stribeck form).
struct Friction {
  FrictionModel model;
  double stribeck_level;       ///< Ce [N]
  double stribeck_velocity;    ///< e1 [m/s] (negative: decays with |Xb'|)
  double coulomb_coefficient;  ///< mu [-]
  double viscous_coefficient;  ///< D [N s/m]
  double stiction_damping;     ///< Bv [N s/m]
  double breakaway_force;      ///< [N] largest force the stuck bearing holds
  // Standard Stribeck form (model = "stribeck"), optional keys:
  //   F = sign(v) [Fc + (Fs - Fc) exp(-(|v|/vs)^2)] + D v
  double coulomb_force;        ///< Fc [N] (optional, default = stribeck_level)
  double static_force;         ///< Fs [N] (optional, default = breakaway_force)
  double stribeck_speed;       ///< vs [m/s] (optional, default = |stribeck_velocity|)
};

/// Which parameter set a pole-assignment design is computed on (convention 12).
enum class DesignSet { PaperDesign, Table };

/// [controller.pole_assignment]
struct PoleAssignment {
  double damping_ratio;       ///< xi [-]
  double natural_frequency;   ///< omega_n [Hz]
  double fast_pole_factor;    ///< mu3..5 = -factor * sigma
  DesignSet design_set;       ///< optional key design_set = "paper_design"|"table"
};

/// One segment of the step/ramp road demand: from `time` the demand moves
/// to `level` [m], linearly over `ramp` [s] (0 = a step).
struct RoadSegment {
  double time;
  double level;
  double ramp;
};

/// [road.step] Section 2.1: demand -> first-order filter -> PI road actuator.
struct StepRoad {
  double amplitude;              ///< [m]
  double filter_time_constant;   ///< [s]
  double pi_proportional;        ///< Kp [1/s]
  double pi_integral;            ///< Ki [1/s^2]
  /// Demand profile in units of `amplitude` (optional key `profile`, a list
  /// of [time, level, ramp]); default: 0 -> +1 at 1 s, -> -1 at 6 s, -> 0 at 11 s.
  std::vector<RoadSegment> profile;
  double duration;               ///< [s] optional, default 15
};

/// [road.iso8608] Eqs. 1-6 and Table I.
struct IsoRoad {
  std::map<char, double> reference_psd;  ///< Phi(Omega0) per class A..E [m^3]
  double waviness;                       ///< w [-]
  double omega_low;                      ///< Omega1 [rad/m]
  double omega_high;                     ///< OmegaN [rad/m]
  std::vector<double> speeds_kmh;        ///< [km/h]
  double duration;                       ///< [s]
  int n_waves;                           ///< N (optional, default 1000)
  bool one_sided_amplitude;              ///< optional: A_n = sqrt(2 Phi dOmega) instead of eq. 4
};

/// [paper_design] Values that reproduce the paper's appendix.
struct PaperDesign {
  double tyre_stiffness;   ///< kt [N/m]
  double chamber_volume;   ///< V [m^3]
  double input_gain;       ///< B[3] [N/(s V)]
};

/// [model] Optional readings of the paper (docs/model-conventions.md).
struct ModelOptions {
  /// Convention 1: false = cos(alpha) on Fhyd only; true = eq. 24 as printed.
  bool cos_on_viscous;
  /// Convention 2: true multiplies the volume rate by cos(alpha).
  bool cos_on_volume_rate;
  /// Convention 3: true adds Mr to Mw.
  bool add_tyre_mass;
  /// Convention 4: true projects ks, bd through the 45 deg unit angle.
  bool passive_unit_angle_applied;
  /// Eqs. 24-25: true computes delta-alpha from the linkage geometry.
  bool delta_alpha_geometry;
  /// Linkage length [m] used for delta-alpha (optional, default Ld).
  double linkage_length;
  /// Gravity [m/s^2] (used by tyre lift-off only; states are deviations).
  double gravity;
};

/// [simulation] Integration and sampling (optional section).
struct Simulation {
  double control_rate;  ///< [Hz] controller sampling, command held between (default 1000)
  double rtol;          ///< integrator relative tolerance (default 1e-7)
  double atol_position; ///< [m] absolute tolerance on displacements (default 1e-9)
  double max_step;      ///< [s] 0 = the integrator's choice
  /// "erk": ARKODE's adaptive explicit Runge-Kutta (Cash-Karp 6(4,5)), a
  /// one-step method: the command held per control period costs it nothing
  /// at the period boundaries. CVODE's linear multistep families, with Newton
  /// and the dense solver: "bdf" (orders 1-5, for stiff parameter sets) and
  /// "adams" (Adams-Moulton, orders 1-12). Error control holds the
  /// tolerances with each.
  std::string method;   ///< default "erk"
  /// A rig whose equations are linear (passive, no friction, no nonlinear
  /// effect) is advanced by its exact discrete-time solution over each
  /// interval instead of CVODE (default true).
  bool exact_linear;
  /// [N] Least net force that makes a body at Xb' = 0 slip (breakaway or
  /// continued slip); below it the bearing holds. A numerical resolution
  /// that keeps stick/slip phases from alternating with zero length where
  /// the applied force sits at the breakaway level (default 1e-3 N: an
  /// acceleration of ~4e-6 m/s^2 on the body).
  double stick_force_resolution;
};

/// [effects] Model extensions found by `qcar diagnose` (optional section).
/// Every value defaults to "no effect"; see plant/include/qcar/plant/effects.h.
struct Effects {
  double damper_compression_coefficient;  ///< bd when Xw' - Xb' > 0 [N s/m] (0 = bd)
  double damper_rebound_coefficient;      ///< bd when Xw' - Xb' < 0 [N s/m] (0 = bd)
  double spring_cubic;                    ///< ks3 [N/m^3] : F = ks d + ks3 d^3
  bool tyre_liftoff;                      ///< tyre spring force may not pull the wheel down
  /// The whole tyre contact force, static load + kt (Xr - Xw) + bt (Xr' - Xw'),
  /// is >= 0: off the road the tyre exerts nothing (spring and damping).
  bool tyre_unilateral;
  double sensor_delay;                    ///< [s] delay of all displacement sensors
  double sensor_delay_xb;                 ///< [s] further delay of the body sensor alone
  double sensor_delay_xw;                 ///< [s] further delay of the wheel sensor alone
  double spool_overlap;                   ///< [m] x0: no orifice flow while |xs| < x0
  std::array<double, 3> sensor_gain;      ///< scale of measured [xr, xb, xw] (1 = none)
  double valve_deadband;                  ///< [V] |ua| below it moves no spool
  double actuator_coulomb;                ///< [N] Coulomb friction on Xb' - Xw' in the actuator
  double actuator_coulomb_velocity;       ///< [m/s] velocity scale of its smooth sign, tanh(v / scale)
};

struct Params {
  Passive passive;
  Actuator actuator;
  Servovalve servovalve;
  Friction friction;
  PoleAssignment pole_assignment;
  StepRoad step_road;
  IsoRoad iso_road;
  PaperDesign paper_design;
  ModelOptions model;
  Simulation simulation;
  Effects effects;
  /// True when the [paper_design] preset was applied: kt and V replaced,
  /// and the linear model's B[3] taken as paper_design.input_gain.
  bool paper_design_applied = false;
  /// Where these came from (file path or "built-in reference set").
  std::string source;
};

std::string to_string(FrictionModel m);
FrictionModel friction_model_from_string(const std::string& s);  // throws ConfigError

}  // namespace qcar::config
