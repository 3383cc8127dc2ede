// qcar compare-laws: the same road with several control laws, in-process
// (run_closed_loop each: what a lockstep DDS run equals bit for bit), and
// their comfort, travel and tyre-load figures side by side (compare_laws.h).
#include <fstream>
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "qcar/controller/law.h"
#include "qcar/cli/cli.h"
#include "qcar/app/commands.h"
#include "qcar/app/cli_util.h"
#include "qcar/cli/params.h"
#include "qcar/sim/compare_laws.h"

namespace qcar::app {

using namespace qcar::sim;  // the in-process runs and figures
namespace {

struct CompareOptions : cli::CommonOptions {  // --params, --preset; --law is a list here
  std::vector<std::string> laws{"passive", "pa", "lqr", "skyhook", "groundhook"};
  std::string road = "step";
  double duration = 0;
  std::string json;
  bool json_given = false;
};

void run_compare(const CompareOptions& o) {
  CompareSpec spec;
  spec.params = cli::load_params(o.params, o.preset);
  try {
    spec.road = road::RoadSpec::parse(o.road);
  } catch (const std::invalid_argument& e) {
    throw UsageError(fmt::format("--road: {}", e.what()));
  }
  if (o.duration < 0) throw UsageError("--duration must be > 0");
  spec.duration = o.duration;
  for (const auto& l : o.laws) {  // every law builds before any run (bad input: exit 2, no output)
    const auto [name, cfg] = controller::split_law_spec(l);
    if (auto why = controller::law_name_error(name); !why.empty()) throw UsageError("--law: " + why);
    try {
      controller::make_law(name, spec.params, cfg);
    } catch (const std::invalid_argument& e) {
      throw UsageError(fmt::format("--law {}: {}", l, e.what()));
    }
  }
  spec.laws = o.laws;
  const auto figs = compare_laws(spec);

  if (o.json_given) {
    nlohmann::json j{{"road", spec.road.to_string()},
                     {"mode", "active"},
                     {"control_rate_hz", spec.params.simulation.control_rate},
                     {"params", spec.params.source},
                     {"preset", o.preset}};
    for (const auto& f : figs) {
      nlohmann::json l{{"spec", f.spec},
                       {"law", f.name},
                       {"samples", f.samples},
                       {"ab_rms", f.ab_rms},
                       {"susp_max_abs_m", f.susp_max},
                       {"susp_rms_m", f.susp_rms},
                       {"tyre_load_max_abs_n", f.tyre_load_max},
                       {"tyre_load_rms_n", f.tyre_load_rms},
                       {"tyre_load_rms_over_static", f.tyre_load_ratio},
                       {"ua_max_abs_v", f.ua_max}};
      if (f.wk) l["iso2631_wk"] = {{"aw_rms", f.aw_rms}, {"crest_factor", f.aw_crest}, {"vdv", f.vdv}};
      j["laws"].push_back(l);
    }
    if (o.json.empty()) {
      std::cout << j.dump(2) << "\n";
    } else {
      std::ofstream f(o.json);
      if (!f) throw UsageError(fmt::format("--json {}: cannot open the file for writing", o.json));
      f << j.dump(2) << "\n";
    }
    if (o.json.empty()) return;
  }
  fmt::print("qcar compare-laws: active rig, road {}, {:.3f} s at {:g} Hz, in-process (= lockstep)\n",
             spec.road.to_string(), figs.empty() ? 0.0 : (figs[0].samples - 1) / spec.params.simulation.control_rate,
             spec.params.simulation.control_rate);
  fmt::print("{:<22} {:>8} {:>8} {:>6} {:>8} {:>9} {:>9} {:>8} {:>8} {:>7} {:>6}\n", "law", "ab rms", "Wk aw", "crest",
             "VDV", "|susp|max", "susp rms", "|Ft|max", "Ft rms", "Ft/stat", "|ua|");
  fmt::print("{:<22} {:>8} {:>8} {:>6} {:>8} {:>9} {:>9} {:>8} {:>8} {:>7} {:>6}\n", "", "m/s^2", "m/s^2", "",
             "m/s^1.75", "mm", "mm", "N", "N", "%", "V");
  bool shock = false;
  for (const auto& f : figs) {
    const bool high = f.wk && f.aw_crest > 9;
    shock = shock || high;
    fmt::print("{:<22} {:>8.4f} {:>8} {:>6} {:>8} {:>9.3f} {:>9.3f} {:>8.1f} {:>8.1f} {:>7.2f} {:>6.2f}\n",
               f.spec.size() > 22 ? "..." + f.spec.substr(f.spec.size() - 19) : f.spec, f.ab_rms,
               f.wk ? fmt::format("{:.4f}", f.aw_rms) : "n/a", f.wk ? fmt::format("{:.1f}{}", f.aw_crest, high ? "*" : "") : "n/a",
               f.wk ? fmt::format("{:.4f}", f.vdv) : "n/a", 1e3 * f.susp_max, 1e3 * f.susp_rms, f.tyre_load_max,
               f.tyre_load_rms, 100 * f.tyre_load_ratio, f.ua_max);
  }
  fmt::print("Wk: ISO 2631-1 weighting of the body acceleration; Ft = kt (Xr - Xw), static load (Mb + Mw) g.\n");
  if (shock) fmt::print("* crest factor > 9: ISO 2631-1's basic RMS method does not apply (a shock); compare VDV.\n");
  if (!o.json.empty()) fmt::print("JSON written to {}\n", o.json);
}

}  // namespace

void add_compare_laws_command(CLI::App& app) {
  auto o = std::make_shared<CompareOptions>();
  CLI::App* sub = app.add_subcommand("compare-laws", "Run the same road with several control laws and compare them");
  sub->add_option("--law", o->laws,
                  "law spec NAME or NAME@CONFIG.toml, repeatable: pa | passive | lqr | skyhook | groundhook | "
                  "plugin:PATH.so (default: passive pa lqr skyhook groundhook)")
      ->take_all();
  sub->add_option("--road", o->road, "step | iso:CLASS:KMH[:SEED] (e.g. iso:D:100:7)");
  sub->add_option("--duration", o->duration, "simulated time [s] (default: the road's own)");
  cli::add_common_options(*sub, *o, cli::kParams | cli::kPreset);
  sub->add_option("--json", o->json, "JSON to FILE, or to stdout without FILE")->expected(0, 1);
  sub->callback([o, sub] {
    CompareOptions opt = *o;
    opt.json_given = sub->count("--json") > 0;
    run_compare(opt);
  });
}

}  // namespace qcar::app
