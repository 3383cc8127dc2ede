// qcar simulate: one closed-loop run in-process, or an open-loop
// re-simulation driven by a measured file's inputs.
#include <chrono>
#include <cmath>
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "qcar/config/load.h"
#include "qcar/controller/law.h"
#include "qcar/controller/provenance.h"
#include "qcar/idl/node.h"
#include "qcar/cli/cli.h"
#include "qcar/app/commands.h"
#include "qcar/app/cli_util.h"
#include "qcar/cli/params.h"
#include "qcar/sim/closed_loop.h"
#include "qcar/sim/open_loop.h"

namespace qcar::app {

using namespace qcar::sim;  // the in-process runs and figures
namespace {

/// The common options (--law, --params, --preset) and simulate's own.
struct SimulateOptions : cli::CommonOptions {
  std::string mode = "active";
  std::string road = "step";
  std::string law_config;
  double duration = 0;
  std::string out;
  idl::JsonOutput json;  ///< --json [FILE]
  std::string friction;
  std::string inputs;
};

double rms_diff(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (std::size_t i = 0; i < a.size(); ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
  return a.empty() ? 0.0 : std::sqrt(s / static_cast<double>(a.size()));
}

void run_simulate(const SimulateOptions& o) {
  config::Params params = cli::load_params(o.params, o.preset);
  if (!o.friction.empty()) {
    try {
      params.friction.model = config::friction_model_from_string(o.friction);
    } catch (const config::ConfigError& e) {
      throw UsageError(fmt::format("--friction: {}", e.what()));
    }
  }
  plant::Mode mode;
  try {
    mode = plant::mode_from_string(o.mode);
  } catch (const std::invalid_argument& e) {
    throw UsageError(fmt::format("--mode: {}", e.what()));
  }
  const auto t0 = std::chrono::steady_clock::now();

  if (!o.inputs.empty()) {
    if (o.out.empty()) throw UsageError("--inputs needs --out FILE.csv");
    recorder::MeasuredData measured;
    try {
      measured = recorder::read_measured_csv(o.inputs, o.mode);
    } catch (const recorder::FormatError& e) {
      throw UsageError(e.what());
    }
    recorder::MeasuredData sim = simulate_inputs(params, mode, measured);
    recorder::write_measured_csv(o.out, sim);
    if (o.json.on) {
      nlohmann::json j{{"inputs", o.inputs}, {"out", o.out}, {"mode", o.mode}, {"rows", sim.rows()},
                       {"params", params.source}};
      for (const char* c : {"xb", "xw", "fhyd", "p1", "p2", "xs", "ab"})
        if (measured.has(c) && sim.has(c)) j["rms_vs_measured"][c] = rms_diff(measured.col(c), sim.col(c));
      j["wall_time_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      o.json.write(j.dump(2));
    }
    return;
  }

  ClosedLoopScenario sc;
  sc.params = params;
  sc.mode = mode;
  try {
    sc.road = road::RoadSpec::parse(o.road);
  } catch (const std::invalid_argument& e) {
    throw UsageError(fmt::format("--road: {}", e.what()));
  }
  sc.controller = !o.law.empty() ? o.law : (mode == plant::Mode::Active ? "pa" : "passive");
  if (auto why = controller::law_name_error(sc.controller); !why.empty()) throw UsageError("--law: " + why);
  try {  // a plugin that does not load, a bad law config: bad input, before the run
    controller::make_law(sc.controller, params, o.law_config);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  sc.controller = controller::law_spec(sc.controller, o.law_config);
  if (o.duration < 0) throw UsageError("--duration must be > 0");
  sc.duration = o.duration;

  ClosedLoopResult r = run_closed_loop(sc);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // What ran, in the CSV header and the JSON (qcar/controller/provenance.h).
  const controller::Provenance prov =
      controller::provenance(params, {o.params, o.preset, r.controller, "qcar simulate", sc.road.to_string()});
  if (!o.out.empty()) {
    auto d = to_measured(r, "qcar simulate");
    for (const auto& [k, v] : prov) d.metadata[k] = v;
    recorder::write_measured_csv(o.out, d);
  }

  const ResponseMetrics m = metrics(r);
  if (o.json.on) {
    nlohmann::json j{{"mode", o.mode},
                     {"controller", r.controller},
                     {"road", sc.road.to_string()},
                     {"friction", config::to_string(params.friction.model)},
                     {"preset", o.preset},
                     {"params", params.source},
                     {"control_rate_hz", r.control_rate},
                     {"samples", r.samples.size()},
                     {"metrics", to_json(m)},
                     {"integrator", {{"steps", r.stats.steps}, {"rhs_evals", r.stats.rhs_evals},
                                     {"jac_evals", r.stats.jac_evals}, {"root_events", r.stats.root_events}}},
                     {"wall_time_s", wall}};
    if (!o.out.empty()) j["out"] = o.out;
    for (const auto& [k, v] : prov) j["provenance"][k] = v;
    o.json.write(j.dump(2));
  }
  if (!o.json.on || !o.json.file.empty()) {
    fmt::print("qcar simulate: {} rig, {} controller, road {}, friction {}, {:.3f} s simulated in {:.3f} s\n",
               o.mode, r.controller, sc.road.to_string(), config::to_string(params.friction.model), m.duration,
               wall);
    fmt::print("  body acceleration    max {:+.4f}  min {:+.4f}  rms {:.4f} m/s^2\n", m.ab_max, m.ab_min, m.ab_rms);
    fmt::print("  suspension Xw-Xb     max {:+.5f}  min {:+.5f}  rms {:.5f} m\n", m.susp_max, m.susp_min, m.susp_rms);
    fmt::print("  tyre deflection Xr-Xw max {:+.6f} min {:+.6f} rms {:.6f} m\n", m.tyre_max, m.tyre_min, m.tyre_rms);
    if (mode == plant::Mode::Active) {
      fmt::print("  servovalve ua        max {:+.3f}  min {:+.3f} V\n", m.ua_max, m.ua_min);
      fmt::print("  hydraulic force      max {:+.1f}  min {:+.1f} N\n", m.fhyd_max, m.fhyd_min);
    }
    if (!o.out.empty()) fmt::print("  signals written to {}\n", o.out);
  }
}

}  // namespace

void add_simulate_command(CLI::App& app) {
  auto opt = std::make_shared<SimulateOptions>();
  CLI::App* sub = app.add_subcommand("simulate", "Simulate the rig in one process (closed loop, or open loop from measured inputs)");
  sub->add_option("--mode", opt->mode, "passive | active")->check(CLI::IsMember({"passive", "active"}));
  sub->add_option("--road", opt->road, "step | iso:CLASS:KMH[:SEED] (e.g. iso:D:100:7)");
  opt->law.clear();  // default: pa when active, passive when passive
  cli::add_common_options(*sub, *opt, cli::kLaw | cli::kParams | cli::kPreset);
  sub->add_option("--law-config", opt->law_config, "the law's config file (TOML numbers; docs/laws.md)");
  sub->add_option("--duration", opt->duration, "simulated time [s] (default: the road's own)");
  sub->add_option("--out", opt->out, "write the signals as a measured-data CSV");
  idl::add_json_option(*sub, opt->json, "the summary");
  sub->add_option("--friction", opt->friction, "override [friction] model: none | simple | general | stribeck");
  sub->add_option("--inputs", opt->inputs, "measured-data CSV whose xr (and ua) drive the model open loop");
  sub->callback([opt] { run_simulate(*opt); });
}

}  // namespace qcar::app
