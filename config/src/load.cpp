// Parameter-file loading: TOML (toml11) -> qcar::config::Params, validated.
#include "qcar/config/load.h"

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <toml.hpp>

namespace qcar::config {
namespace {

// Walks one TOML table, remembers which keys were read, and refuses the
// ones that were not (unknown keys) when done.
class Section {
 public:
  Section(const toml::value* table, std::string name, std::string origin, bool optional)
      : table_(table), name_(std::move(name)), origin_(std::move(origin)), optional_(optional) {}

  bool present() const { return table_ != nullptr; }

  bool has(const std::string& key) const { return table_ && table_->contains(key); }

  const toml::value& raw(const std::string& key) {
    used_.insert(key);
    return table_->at(key);
  }

  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw ConfigError(fmt::format("{}: [{}] {}: {}", origin_, name_, key, what));
  }

  double number(const std::string& key) {
    if (!has(key)) fail(key, "missing key (a number is required)");
    return as_number(key, raw(key));
  }
  double number_or(const std::string& key, double fallback) {
    return has(key) ? as_number(key, raw(key)) : fallback;
  }
  // A strictly positive physical quantity.
  double positive(const std::string& key) { return check_positive(key, number(key)); }
  double positive_or(const std::string& key, double fallback) {
    return check_positive(key, number_or(key, fallback));
  }
  double non_negative(const std::string& key) { return check_non_negative(key, number(key)); }
  double non_negative_or(const std::string& key, double fallback) {
    return check_non_negative(key, number_or(key, fallback));
  }
  bool boolean_or(const std::string& key, bool fallback) {
    if (!has(key)) return fallback;
    const auto& v = raw(key);
    if (!v.is_boolean()) fail(key, fmt::format("expected true or false, got {}", type_name(v)));
    return v.as_boolean();
  }
  std::string string(const std::string& key) {
    if (!has(key)) fail(key, "missing key (a string is required)");
    return as_string(key, raw(key));
  }
  std::string string_or(const std::string& key, const std::string& fallback) {
    return has(key) ? as_string(key, raw(key)) : fallback;
  }
  std::vector<double> numbers(const std::string& key) {
    if (!has(key)) fail(key, "missing key (an array of numbers is required)");
    return as_numbers(key, raw(key));
  }
  std::vector<double> numbers_or(const std::string& key, std::vector<double> fallback) {
    return has(key) ? as_numbers(key, raw(key)) : fallback;
  }
  std::vector<std::vector<double>> rows_or(const std::string& key,
                                           std::vector<std::vector<double>> fallback) {
    if (!has(key)) return fallback;
    const auto& v = raw(key);
    if (!v.is_array()) fail(key, fmt::format("expected an array of arrays, got {}", type_name(v)));
    std::vector<std::vector<double>> out;
    for (const auto& row : v.as_array()) out.push_back(as_numbers(key, row));
    return out;
  }
  const toml::value& table(const std::string& key) {
    if (!has(key)) fail(key, "missing key (a table is required)");
    const auto& v = raw(key);
    if (!v.is_table()) fail(key, fmt::format("expected a table, got {}", type_name(v)));
    return v;
  }

  // Refuses every key that no accessor asked for.
  void finish(const std::set<std::string>& subsections = {}) const {
    if (!table_) return;
    for (const auto& [key, value] : table_->as_table()) {
      if (used_.count(key) || subsections.count(key)) continue;
      fail(key, "unknown key");
    }
  }

  static std::string type_name(const toml::value& v) {
    std::ostringstream os;
    os << v.type();
    return os.str();
  }

 private:
  double as_number(const std::string& key, const toml::value& v) const {
    double x = 0;
    if (v.is_floating()) x = v.as_floating();
    else if (v.is_integer()) x = static_cast<double>(v.as_integer());
    else fail(key, fmt::format("expected a number, got {}", type_name(v)));
    if (!std::isfinite(x)) fail(key, "value is not finite");
    return x;
  }
  std::string as_string(const std::string& key, const toml::value& v) const {
    if (!v.is_string()) fail(key, fmt::format("expected a string, got {}", type_name(v)));
    return v.as_string().str;
  }
  std::vector<double> as_numbers(const std::string& key, const toml::value& v) const {
    if (!v.is_array()) fail(key, fmt::format("expected an array of numbers, got {}", type_name(v)));
    std::vector<double> out;
    for (const auto& e : v.as_array()) out.push_back(as_number(key, e));
    return out;
  }
  double check_positive(const std::string& key, double x) const {
    if (!(x > 0)) fail(key, fmt::format("non-physical value {} (must be > 0)", x));
    return x;
  }
  double check_non_negative(const std::string& key, double x) const {
    if (!(x >= 0)) fail(key, fmt::format("non-physical value {} (must be >= 0)", x));
    return x;
  }

  const toml::value* table_;
  std::string name_;
  std::string origin_;
  bool optional_;
  std::set<std::string> used_;
};

const toml::value* find_table(const toml::value& root, const std::string& dotted) {
  const toml::value* cur = &root;
  std::stringstream ss(dotted);
  std::string part;
  while (std::getline(ss, part, '.')) {
    if (!cur->is_table() || !cur->contains(part)) return nullptr;
    cur = &cur->at(part);
  }
  return cur;
}

Section required_section(const toml::value& root, const std::string& name, const std::string& origin) {
  const toml::value* t = find_table(root, name);
  if (!t) throw ConfigError(fmt::format("{}: [{}]: missing section", origin, name));
  if (!t->is_table()) throw ConfigError(fmt::format("{}: [{}]: expected a table", origin, name));
  return Section(t, name, origin, false);
}

Section optional_section(const toml::value& root, const std::string& name, const std::string& origin) {
  const toml::value* t = find_table(root, name);
  if (t && !t->is_table()) throw ConfigError(fmt::format("{}: [{}]: expected a table", origin, name));
  return Section(t, name, origin, true);
}

/// [passive]
void read_passive(const toml::value& root, const std::string& origin, Params& p) {
  auto s = required_section(root, "passive", origin);
  p.passive.body_mass = s.positive("body_mass");
  p.passive.wheel_mass = s.positive("wheel_mass");
  p.passive.tyre_mass = s.non_negative("tyre_mass");
  p.passive.spring_stiffness = s.non_negative("spring_stiffness");
  p.passive.damper_coefficient = s.non_negative("damper_coefficient");
  p.passive.damper_free_length = s.positive("damper_free_length");
  p.passive.passive_unit_angle = s.number("passive_unit_angle");
  if (!(p.passive.passive_unit_angle >= 0 && p.passive.passive_unit_angle < 90))
    s.fail("passive_unit_angle", "must be in [0, 90) degrees");
  p.passive.tyre_stiffness = s.positive("tyre_stiffness");
  p.passive.tyre_damping = s.non_negative("tyre_damping");
  s.finish();
}

/// [actuator]
void read_actuator(const toml::value& root, const std::string& origin, Params& p) {
  auto s = required_section(root, "actuator", origin);
  p.actuator.angle = s.number("angle");
  if (!(p.actuator.angle >= 0 && p.actuator.angle < 90)) s.fail("angle", "must be in [0, 90) degrees");
  p.actuator.area = s.positive("area");
  p.actuator.viscous_damping = s.non_negative("viscous_damping");
  p.actuator.chamber_volume = s.positive("chamber_volume");
  p.actuator.bulk_modulus = s.positive("bulk_modulus");
  p.actuator.leakage_resistance = s.positive("leakage_resistance");
  p.actuator.supply_pressure = s.positive("supply_pressure");
  s.finish();
}

/// [servovalve]
void read_servovalve(const toml::value& root, const std::string& origin, Params& p) {
  auto s = required_section(root, "servovalve", origin);
  p.servovalve.time_constant = s.positive("time_constant");
  p.servovalve.spool_gain = s.positive("spool_gain");
  p.servovalve.flow_constant = s.positive("flow_constant");
  p.servovalve.voltage_limit = s.positive("voltage_limit");
  p.servovalve.da_gain = s.positive("da_gain");
  p.servovalve.forward_gain = s.positive("forward_gain");
  p.servovalve.ad_gain = s.positive("ad_gain");
  auto g = s.numbers("transducer_gains");
  if (g.size() != 5) s.fail("transducer_gains", fmt::format("expected 5 numbers, got {}", g.size()));
  for (size_t i = 0; i < 5; ++i) {
    if (!(g[i] > 0)) s.fail("transducer_gains", fmt::format("element {} = {} must be > 0", i, g[i]));
    p.servovalve.transducer_gains[i] = g[i];
  }
  s.finish();
}

/// [friction]
void read_friction(const toml::value& root, const std::string& origin, Params& p) {
  auto s = required_section(root, "friction", origin);
  try {
    p.friction.model = friction_model_from_string(s.string("model"));
  } catch (const ConfigError& e) {
    s.fail("model", e.what());
  }
  p.friction.stribeck_level = s.non_negative("stribeck_level");
  p.friction.stribeck_velocity = s.number("stribeck_velocity");
  if (p.friction.stribeck_velocity == 0) s.fail("stribeck_velocity", "must not be 0");
  p.friction.coulomb_coefficient = s.non_negative("coulomb_coefficient");
  p.friction.viscous_coefficient = s.non_negative("viscous_coefficient");
  p.friction.stiction_damping = s.non_negative("stiction_damping");
  p.friction.breakaway_force = s.non_negative("breakaway_force");
  p.friction.coulomb_force = s.non_negative_or("coulomb_force", p.friction.stribeck_level);
  p.friction.static_force = s.non_negative_or("static_force", p.friction.breakaway_force);
  p.friction.stribeck_speed = s.positive_or("stribeck_speed", std::abs(p.friction.stribeck_velocity));
  s.finish();
}

/// [controller.pole_assignment] (and nothing else in [controller])
void read_controller(const toml::value& root, const std::string& origin, Params& p) {
  auto s = required_section(root, "controller.pole_assignment", origin);
  p.pole_assignment.damping_ratio = s.positive("damping_ratio");
  if (p.pole_assignment.damping_ratio >= 1) s.fail("damping_ratio", "must be < 1 (complex dominant poles)");
  p.pole_assignment.natural_frequency = s.positive("natural_frequency");
  p.pole_assignment.fast_pole_factor = s.positive("fast_pole_factor");
  auto set = s.string_or("design_set", "paper_design");
  if (set == "paper_design") p.pole_assignment.design_set = DesignSet::PaperDesign;
  else if (set == "table") p.pole_assignment.design_set = DesignSet::Table;
  else s.fail("design_set", fmt::format("'{}' is not one of paper_design, table", set));
  s.finish();
  auto c = required_section(root, "controller", origin);
  c.finish({"pole_assignment"});
}

/// [road.step]
void read_step_road(const toml::value& root, const std::string& origin, Params& p) {
  auto s = required_section(root, "road.step", origin);
  p.step_road.amplitude = s.positive("amplitude");
  p.step_road.filter_time_constant = s.positive("filter_time_constant");
  p.step_road.pi_proportional = s.positive("pi_proportional");
  p.step_road.pi_integral = s.non_negative("pi_integral");
  auto rows = s.rows_or("profile", {{1.0, 1.0, 0.0}, {6.0, -1.0, 0.0}, {11.0, 0.0, 0.0}});
  double last = -1;
  for (const auto& r : rows) {
    if (r.size() != 3) s.fail("profile", "each entry must be [time, level, ramp]");
    if (!(r[0] >= 0) || r[0] < last) s.fail("profile", "segment times must be >= 0 and non-decreasing");
    if (!(r[2] >= 0)) s.fail("profile", "ramp durations must be >= 0");
    last = r[0];
    p.step_road.profile.push_back({r[0], r[1], r[2]});
  }
  p.step_road.duration = s.positive_or("duration", 15.0);
  s.finish();
}

/// [road.iso8608] (and nothing else in [road])
void read_iso_road(const toml::value& root, const std::string& origin, Params& p) {
  auto s = required_section(root, "road.iso8608", origin);
  const auto& psd = s.table("reference_psd");
  Section ps(&psd, "road.iso8608.reference_psd", origin, false);
  for (char c : std::string("ABCDE")) p.iso_road.reference_psd[c] = ps.positive(std::string(1, c));
  ps.finish();
  p.iso_road.waviness = s.positive("waviness");
  p.iso_road.omega_low = s.positive("omega_low");
  p.iso_road.omega_high = s.positive("omega_high");
  if (p.iso_road.omega_high <= p.iso_road.omega_low) s.fail("omega_high", "must be > omega_low");
  p.iso_road.speeds_kmh = s.numbers("speeds_kmh");
  for (double v : p.iso_road.speeds_kmh)
    if (!(v > 0)) s.fail("speeds_kmh", "speeds must be > 0");
  p.iso_road.duration = s.positive("duration");
  double n = s.number_or("n_waves", 1000);
  if (n < 2 || n != std::floor(n) || n > 1e6) s.fail("n_waves", "must be a whole number in [2, 1e6]");
  p.iso_road.n_waves = static_cast<int>(n);
  p.iso_road.one_sided_amplitude = s.boolean_or("one_sided_amplitude", false);
  s.finish();
  auto r = required_section(root, "road", origin);
  r.finish({"step", "iso8608"});
}

/// [paper_design]
void read_paper_design(const toml::value& root, const std::string& origin, Params& p) {
  auto s = required_section(root, "paper_design", origin);
  p.paper_design.tyre_stiffness = s.positive("tyre_stiffness");
  p.paper_design.chamber_volume = s.positive("chamber_volume");
  p.paper_design.input_gain = s.positive("input_gain");
  s.finish();
}

/// [model] (optional; its linkage_length defaults to [passive])
void read_model(const toml::value& root, const std::string& origin, Params& p) {
  auto s = optional_section(root, "model", origin);
  p.model.cos_on_viscous = s.boolean_or("cos_on_viscous", false);
  p.model.cos_on_volume_rate = s.boolean_or("cos_on_volume_rate", false);
  p.model.add_tyre_mass = s.boolean_or("add_tyre_mass", false);
  p.model.passive_unit_angle_applied = s.boolean_or("passive_unit_angle_applied", false);
  p.model.delta_alpha_geometry = s.boolean_or("delta_alpha_geometry", false);
  p.model.linkage_length = s.positive_or("linkage_length", p.passive.damper_free_length);
  p.model.gravity = s.positive_or("gravity", 9.81);
  s.finish();
}

/// [simulation] (optional)
void read_simulation(const toml::value& root, const std::string& origin, Params& p) {
  auto s = optional_section(root, "simulation", origin);
  p.simulation.control_rate = s.positive_or("control_rate", 1000.0);
  p.simulation.rtol = s.positive_or("rtol", 1e-7);
  p.simulation.atol_position = s.positive_or("atol_position", 1e-9);
  p.simulation.max_step = s.non_negative_or("max_step", 0.0);
  p.simulation.method = s.string_or("method", "erk");
  if (p.simulation.method != "adams" && p.simulation.method != "bdf" && p.simulation.method != "erk")
    s.fail("method", fmt::format("'{}' is not one of adams, bdf, erk", p.simulation.method));
  p.simulation.exact_linear = s.boolean_or("exact_linear", true);
  p.simulation.stick_force_resolution = s.positive_or("stick_force_resolution", 1e-3);
  s.finish();
}

/// [effects] (optional)
void read_effects(const toml::value& root, const std::string& origin, Params& p) {
  auto s = optional_section(root, "effects", origin);
  p.effects.damper_compression_coefficient = s.non_negative_or("damper_compression_coefficient", 0.0);
  p.effects.damper_rebound_coefficient = s.non_negative_or("damper_rebound_coefficient", 0.0);
  p.effects.spring_cubic = s.number_or("spring_cubic", 0.0);
  p.effects.tyre_liftoff = s.boolean_or("tyre_liftoff", false);
  p.effects.tyre_unilateral = s.boolean_or("tyre_unilateral", false);
  p.effects.sensor_delay = s.non_negative_or("sensor_delay", 0.0);
  p.effects.sensor_delay_xb = s.non_negative_or("sensor_delay_xb", 0.0);
  p.effects.sensor_delay_xw = s.non_negative_or("sensor_delay_xw", 0.0);
  p.effects.spool_overlap = s.non_negative_or("spool_overlap", 0.0);
  auto g = s.numbers_or("sensor_gain", {1.0, 1.0, 1.0});
  if (g.size() != 3) s.fail("sensor_gain", "expected 3 numbers [xr, xb, xw]");
  for (size_t i = 0; i < 3; ++i) {
    if (!(g[i] > 0)) s.fail("sensor_gain", "gains must be > 0");
    p.effects.sensor_gain[i] = g[i];
  }
  p.effects.valve_deadband = s.non_negative_or("valve_deadband", 0.0);
  p.effects.actuator_coulomb = s.non_negative_or("actuator_coulomb", 0.0);
  p.effects.actuator_coulomb_velocity = s.positive_or("actuator_coulomb_velocity", 1e-3);
  s.finish();
}

/// Every top-level table is one of the sections read above.
void reject_unknown_sections(const toml::value& root, const std::string& origin) {
  static const std::set<std::string> kTop = {"passive", "actuator", "servovalve", "friction",
                                             "controller", "road", "paper_design", "model",
                                             "simulation", "effects"};
  for (const auto& [key, value] : root.as_table())
    if (!kTop.count(key)) throw ConfigError(fmt::format("{}: [{}]: unknown section", origin, key));
}

Params from_toml(const toml::value& root, const std::string& origin) {
  if (!root.is_table()) throw ConfigError(origin + ": not a TOML table");
  Params p;
  p.source = origin;

  read_passive(root, origin, p);
  read_actuator(root, origin, p);
  read_servovalve(root, origin, p);
  read_friction(root, origin, p);
  read_controller(root, origin, p);
  read_step_road(root, origin, p);
  read_iso_road(root, origin, p);
  read_paper_design(root, origin, p);
  read_model(root, origin, p);
  read_simulation(root, origin, p);
  read_effects(root, origin, p);
  reject_unknown_sections(root, origin);
  return p;
}

}  // namespace

std::string to_string(FrictionModel m) {
  switch (m) {
    case FrictionModel::None: return "none";
    case FrictionModel::Simple: return "simple";
    case FrictionModel::General: return "general";
    case FrictionModel::Stribeck: return "stribeck";
  }
  return "none";
}

FrictionModel friction_model_from_string(const std::string& s) {
  if (s == "none") return FrictionModel::None;
  if (s == "simple") return FrictionModel::Simple;
  if (s == "general") return FrictionModel::General;
  if (s == "stribeck") return FrictionModel::Stribeck;
  throw ConfigError(fmt::format("'{}' is not one of none, simple, general, stribeck", s));
}

Preset preset_from_string(const std::string& s) {
  if (s == "table") return Preset::Table;
  if (s == "paper-design" || s == "paper_design") return Preset::PaperDesign;
  throw ConfigError(fmt::format("preset '{}' is not one of table, paper-design", s));
}

Params parse_params(std::string_view text, const std::string& origin) {
  std::istringstream in{std::string(text)};
  toml::value root;
  try {
    root = toml::parse(in, origin);
  } catch (const std::exception& e) {
    throw ConfigError(fmt::format("{}: TOML syntax error: {}", origin, e.what()));
  }
  return from_toml(root, origin);
}

namespace {
toml::value parse_root(std::string_view text, const std::string& origin) {
  std::istringstream in{std::string(text)};
  try {
    return toml::parse(in, origin);
  } catch (const std::exception& e) {
    throw ConfigError(fmt::format("{}: TOML syntax error: {}", origin, e.what()));
  }
}

// Deep merge: every key of `over` replaces the one of `base`; tables merge
// key by key (arrays are replaced whole).
void merge_into(toml::value& base, const toml::value& over) {
  auto& bt = base.as_table();
  for (const auto& [k, v] : over.as_table()) {
    const auto it = bt.find(k);
    if (it != bt.end() && it->second.is_table() && v.is_table())
      merge_into(it->second, v);
    else
      bt[k] = v;
  }
}
}  // namespace

Params parse_params_overlay(std::string_view text, const std::string& origin) {
  toml::value over = parse_root(text, origin);
  if (!over.is_table()) throw ConfigError(origin + ": not a TOML table");
  toml::value root = parse_root(reference_toml_text(), "built-in reference set");
  merge_into(root, over);
  Params p = from_toml(root, origin);
  p.source = origin;
  return p;
}

Params load_params_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(fmt::format("{}: cannot open parameter file", path));
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_params_overlay(ss.str(), path);
}

Params reference_params() { return parse_params(reference_toml_text(), "built-in reference set"); }

Params load_params(const std::string& path, const std::string& preset) {
  Params p = path.empty() ? reference_params() : load_params_file(path);
  return apply_preset(std::move(p), preset_from_string(preset));
}

Params apply_preset(Params p, Preset preset) {
  if (preset == Preset::PaperDesign && !p.paper_design_applied) {
    p.passive.tyre_stiffness = p.paper_design.tyre_stiffness;
    p.actuator.chamber_volume = p.paper_design.chamber_volume;
    p.paper_design_applied = true;
  }
  return p;
}

}  // namespace qcar::config
