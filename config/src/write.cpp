// Params -> TOML text in the reference layout (used for --extended-params).
#include <sstream>

#include <fmt/format.h>

#include "qcar/config/load.h"

namespace qcar::config {
namespace {
std::string num(double x) { return fmt::format("{:.17g}", x); }
std::string boolean(bool b) { return b ? "true" : "false"; }
}  // namespace

std::string to_toml(const Params& p) {
  std::ostringstream o;
  o << "# qcar parameter set written by qcar (source: " << p.source << ")\n";
  if (p.paper_design_applied)
    o << "# NOTE: written with the paper-design preset applied (kt, V substituted).\n";
  o << "\n[passive]\n"
    << "body_mass = " << num(p.passive.body_mass) << "\n"
    << "wheel_mass = " << num(p.passive.wheel_mass) << "\n"
    << "tyre_mass = " << num(p.passive.tyre_mass) << "\n"
    << "spring_stiffness = " << num(p.passive.spring_stiffness) << "\n"
    << "damper_coefficient = " << num(p.passive.damper_coefficient) << "\n"
    << "damper_free_length = " << num(p.passive.damper_free_length) << "\n"
    << "passive_unit_angle = " << num(p.passive.passive_unit_angle) << "\n"
    << "tyre_stiffness = " << num(p.passive.tyre_stiffness) << "\n"
    << "tyre_damping = " << num(p.passive.tyre_damping) << "\n";
  o << "\n[actuator]\n"
    << "angle = " << num(p.actuator.angle) << "\n"
    << "area = " << num(p.actuator.area) << "\n"
    << "viscous_damping = " << num(p.actuator.viscous_damping) << "\n"
    << "chamber_volume = " << num(p.actuator.chamber_volume) << "\n"
    << "bulk_modulus = " << num(p.actuator.bulk_modulus) << "\n"
    << "leakage_resistance = " << num(p.actuator.leakage_resistance) << "\n"
    << "supply_pressure = " << num(p.actuator.supply_pressure) << "\n";
  const auto& g = p.servovalve.transducer_gains;
  o << "\n[servovalve]\n"
    << "time_constant = " << num(p.servovalve.time_constant) << "\n"
    << "spool_gain = " << num(p.servovalve.spool_gain) << "\n"
    << "flow_constant = " << num(p.servovalve.flow_constant) << "\n"
    << "voltage_limit = " << num(p.servovalve.voltage_limit) << "\n"
    << "da_gain = " << num(p.servovalve.da_gain) << "\n"
    << "forward_gain = " << num(p.servovalve.forward_gain) << "\n"
    << "ad_gain = " << num(p.servovalve.ad_gain) << "\n"
    << "transducer_gains = [" << num(g[0]) << ", " << num(g[1]) << ", " << num(g[2]) << ", "
    << num(g[3]) << ", " << num(g[4]) << "]\n";
  o << "\n[friction]\n"
    << "model = \"" << to_string(p.friction.model) << "\"\n"
    << "stribeck_level = " << num(p.friction.stribeck_level) << "\n"
    << "stribeck_velocity = " << num(p.friction.stribeck_velocity) << "\n"
    << "coulomb_coefficient = " << num(p.friction.coulomb_coefficient) << "\n"
    << "viscous_coefficient = " << num(p.friction.viscous_coefficient) << "\n"
    << "stiction_damping = " << num(p.friction.stiction_damping) << "\n"
    << "breakaway_force = " << num(p.friction.breakaway_force) << "\n"
    << "coulomb_force = " << num(p.friction.coulomb_force) << "\n"
    << "static_force = " << num(p.friction.static_force) << "\n"
    << "stribeck_speed = " << num(p.friction.stribeck_speed) << "\n";
  o << "\n[controller.pole_assignment]\n"
    << "damping_ratio = " << num(p.pole_assignment.damping_ratio) << "\n"
    << "natural_frequency = " << num(p.pole_assignment.natural_frequency) << "\n"
    << "fast_pole_factor = " << num(p.pole_assignment.fast_pole_factor) << "\n"
    << "design_set = \""
    << (p.pole_assignment.design_set == DesignSet::PaperDesign ? "paper_design" : "table") << "\"\n";
  o << "\n[road.step]\n"
    << "amplitude = " << num(p.step_road.amplitude) << "\n"
    << "filter_time_constant = " << num(p.step_road.filter_time_constant) << "\n"
    << "pi_proportional = " << num(p.step_road.pi_proportional) << "\n"
    << "pi_integral = " << num(p.step_road.pi_integral) << "\n"
    << "profile = [";
  for (size_t i = 0; i < p.step_road.profile.size(); ++i) {
    const auto& s = p.step_road.profile[i];
    o << (i ? ", " : "") << "[" << num(s.time) << ", " << num(s.level) << ", " << num(s.ramp) << "]";
  }
  o << "]\n"
    << "duration = " << num(p.step_road.duration) << "\n";
  o << "\n[road.iso8608]\n"
    << "reference_psd = { ";
  bool first = true;
  for (const auto& [c, v] : p.iso_road.reference_psd) {
    o << (first ? "" : ", ") << c << " = " << num(v);
    first = false;
  }
  o << " }\n"
    << "waviness = " << num(p.iso_road.waviness) << "\n"
    << "omega_low = " << num(p.iso_road.omega_low) << "\n"
    << "omega_high = " << num(p.iso_road.omega_high) << "\n"
    << "speeds_kmh = [";
  for (size_t i = 0; i < p.iso_road.speeds_kmh.size(); ++i)
    o << (i ? ", " : "") << num(p.iso_road.speeds_kmh[i]);
  o << "]\n"
    << "duration = " << num(p.iso_road.duration) << "\n"
    << "n_waves = " << p.iso_road.n_waves << "\n"
    << "one_sided_amplitude = " << boolean(p.iso_road.one_sided_amplitude) << "\n";
  o << "\n[paper_design]\n"
    << "tyre_stiffness = " << num(p.paper_design.tyre_stiffness) << "\n"
    << "chamber_volume = " << num(p.paper_design.chamber_volume) << "\n"
    << "input_gain = " << num(p.paper_design.input_gain) << "\n";
  o << "\n[model]\n"
    << "cos_on_viscous = " << boolean(p.model.cos_on_viscous) << "\n"
    << "cos_on_volume_rate = " << boolean(p.model.cos_on_volume_rate) << "\n"
    << "add_tyre_mass = " << boolean(p.model.add_tyre_mass) << "\n"
    << "passive_unit_angle_applied = " << boolean(p.model.passive_unit_angle_applied) << "\n"
    << "delta_alpha_geometry = " << boolean(p.model.delta_alpha_geometry) << "\n"
    << "linkage_length = " << num(p.model.linkage_length) << "\n"
    << "gravity = " << num(p.model.gravity) << "\n";
  o << "\n[simulation]\n"
    << "control_rate = " << num(p.simulation.control_rate) << "\n"
    << "rtol = " << num(p.simulation.rtol) << "\n"
    << "atol_position = " << num(p.simulation.atol_position) << "\n"
    << "max_step = " << num(p.simulation.max_step) << "\n"
    << "method = \"" << p.simulation.method << "\"\n"
    << "exact_linear = " << boolean(p.simulation.exact_linear) << "\n"
    << "stick_force_resolution = " << num(p.simulation.stick_force_resolution) << "\n";
  const auto& e = p.effects;
  o << "\n[effects]\n"
    << "damper_compression_coefficient = " << num(e.damper_compression_coefficient) << "\n"
    << "damper_rebound_coefficient = " << num(e.damper_rebound_coefficient) << "\n"
    << "spring_cubic = " << num(e.spring_cubic) << "\n"
    << "tyre_liftoff = " << boolean(e.tyre_liftoff) << "\n"
    << "tyre_unilateral = " << boolean(e.tyre_unilateral) << "\n"
    << "sensor_delay = " << num(e.sensor_delay) << "\n"
    << "sensor_delay_xb = " << num(e.sensor_delay_xb) << "\n"
    << "sensor_delay_xw = " << num(e.sensor_delay_xw) << "\n"
    << "spool_overlap = " << num(e.spool_overlap) << "\n"
    << "sensor_gain = [" << num(e.sensor_gain[0]) << ", " << num(e.sensor_gain[1]) << ", "
    << num(e.sensor_gain[2]) << "]\n"
    << "valve_deadband = " << num(e.valve_deadband) << "\n"
    << "actuator_coulomb = " << num(e.actuator_coulomb) << "\n"
    << "actuator_coulomb_velocity = " << num(e.actuator_coulomb_velocity) << "\n";
  return o.str();
}

}  // namespace qcar::config
