// `qcar diagnose` and `qcar diagnose-generate` (see cli.h).
#include "qcar/diagnose/cli.h"

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "qcar/config/load.h"
#include "qcar/diagnose/diagnose.h"
#include "qcar/diagnose/generate.h"
#include "qcar/diagnose/json.h"
#include "qcar/diagnose/report.h"
#include "qcar/recorder/tools.h"
#include "qcar/config/provenance.h"
#include "qcar/cli/cli.h"

namespace qcar::diagnose {
namespace {

struct DiagnoseArgs {
  std::string input, mode, params, json, report, extended;
  double train_fraction = 0.65;
  std::vector<std::string> only;
  int threads = 2;
  bool quiet = false;
};

struct GenerateArgs {
  std::string mode = "passive", out, truth, road = "step";
  double duration = 10, rate = 1000, noise_scale = 1;
  std::uint64_t seed = 1;
  bool zoh = false;
};

// Several outputs, all or none: each written to a temporary beside its
// target, renamed only when every one was written.
void write_all(const std::vector<std::pair<std::string, std::string>>& files) {
  std::vector<std::pair<std::string, std::string>> tmp;
  try {
    for (const auto& [path, text] : files) {
      const std::string t = fmt::format("{}.tmp.{}", path, static_cast<long>(getpid()));
      std::ofstream f(t, std::ios::binary);
      f << text;
      f.close();
      if (!f) throw std::runtime_error(fmt::format("qcar diagnose: cannot write '{}'", path));
      tmp.emplace_back(t, path);
    }
    for (const auto& [t, path] : tmp) std::filesystem::rename(t, path);
  } catch (...) {
    std::error_code ec;
    for (const auto& [t, path] : tmp) std::filesystem::remove(t, ec);
    throw;
  }
}

/// The baseline: --params FILE, else the parameter set the data were made
/// with when their header says (a qcar run's signals.csv, an export of its
/// recording: params_differs and preset, checked against params_hash), else
/// the nominal reference set. Says which on stderr (unless quiet).
config::Params baseline_params(const std::string& file, const recorder::MeasuredData& m, bool quiet) {
  const auto say = [&](const std::string& s) {
    if (!quiet) std::fprintf(stderr, "qcar diagnose: baseline: %s\n", s.c_str());
  };
  if (!file.empty()) {
    say(fmt::format("{} (--params)", file));
    return config::load_params_file(file);
  }
  const auto it = m.metadata.find("params_hash");
  if (it != m.metadata.end() && m.metadata.count("params_differs")) {
    const std::string from = m.metadata.count("params_file") ? m.metadata.at("params_file") : "?";
    const std::string preset = m.metadata.count("preset") ? m.metadata.at("preset") : "table";
    config::Params p = config::apply_preset(
        config::parse_params_overlay(config::overlay_from_diff_line(m.metadata.at("params_differs")),
                                     fmt::format("the parameter set of {} ({})", m.origin, from)),
        config::preset_from_string(preset));
    if (config::params_hash(p) != it->second)
      throw config::ConfigError(fmt::format("{}: its header's parameter set ({}, preset {}) does not rebuild to its "
                                            "params_hash {}: give the baseline with --params",
                                            m.origin, from, preset, it->second));
    say(fmt::format("the data's own parameter set ({}, preset {}, {})", from, preset, it->second));
    return p;
  }
  say("the nominal reference set (the data name no parameter set; --params FILE to give one)");
  return config::reference_params();
}

void run_diagnose(const DiagnoseArgs& a) {
  recorder::MeasuredData m;
  config::Params base;
  plant::Mode mode;
  try {
    if (a.input.size() > 5 && a.input.substr(a.input.size() - 5) == ".mcap") {
      // A recording: its measured-data table as `qcar record export` builds
      // it (the command the controller actually sent becomes ua).
      std::ostringstream log;
      try {
        m = recorder::export_measured(a.input, recorder::ExportOptions{}, log);
      } catch (const std::runtime_error& e) {
        throw cli::UsageError(e.what());
      }
      if (!a.quiet && !log.str().empty()) std::fprintf(stderr, "qcar diagnose: %s", log.str().c_str());
      m.origin = a.input;
    } else {
      m = recorder::read_measured_csv(a.input);
    }
    base = baseline_params(a.params, m, a.quiet);
    mode = resolve_mode(m, a.mode.empty() ? std::nullopt : std::optional<std::string>(a.mode));
  } catch (const recorder::FormatError& e) {
    throw cli::UsageError(e.what());
  } catch (const config::ConfigError& e) {
    throw cli::UsageError(e.what());
  } catch (const InputError& e) {
    throw cli::UsageError(e.what());
  }
  Options opt;
  opt.train_fraction = a.train_fraction;
  opt.only = a.only;
  opt.fit.threads = a.threads;
  if (!a.quiet) opt.progress = [](const std::string& s) { std::fprintf(stderr, "qcar diagnose: %s\n", s.c_str()); };
  Result r;
  try {
    r = run_diagnosis(m, mode, base, opt);
  } catch (const InputError& e) {
    throw cli::UsageError(e.what());
  }
  std::vector<std::pair<std::string, std::string>> out;
  if (!a.json.empty() && a.json != "-") out.emplace_back(a.json, to_json(r));
  if (!a.report.empty()) out.emplace_back(a.report, render_report(r));
  if (!a.extended.empty()) out.emplace_back(a.extended, config::to_toml(r.extended_params));
  write_all(out);
  if (a.json == "-") {  // --json without FILE: the JSON is stdout
    std::printf("%s\n", to_json(r).c_str());
    return;
  }
  std::printf("%s\n", r.summary.c_str());
  for (const auto& c : r.causes) std::printf("  cause: %s - %s\n", c.name.c_str(), c.evidence.c_str());
}

void run_generate(const GenerateArgs& a) {
  GenerateSpec s;
  try {
    s.mode = plant::mode_from_string(a.mode);
    s.truth = a.truth.empty() ? config::reference_params() : config::load_params_file(a.truth);
  } catch (const std::invalid_argument& e) {
    throw cli::UsageError(e.what());
  } catch (const config::ConfigError& e) {
    throw cli::UsageError(e.what());
  }
  s.road = a.road;
  s.duration = a.duration;
  s.rate = a.rate;
  s.seed = a.seed;
  s.ua_zoh = a.zoh;
  s.noise = default_noise();
  for (auto& [k, v] : s.noise) v.sigma *= a.noise_scale;
  auto d = generate(s);
  d.metadata["source"] += a.truth.empty() ? " truth=reference" : " truth=" + a.truth;
  recorder::write_measured_csv(a.out, d);
}

}  // namespace

void add_diagnose_command(CLI::App& app) {
  auto da = std::make_shared<DiagnoseArgs>();
  CLI::App* d = app.add_subcommand("diagnose", "What the simulation gets wrong on measured data, its cause, the "
                                               "extended model and the held-out gain");
  d->add_option("input", da->input, "measured-data CSV (docs/measured-data-format.md) or an MCAP recording of a qcar run (.mcap)")->required();
  d->add_option("--mode", da->mode, "passive | active (default: the file's 'mode:')");
  d->add_option("--params", da->params,
                "baseline parameter file (default: the parameter set the data's header names, as a qcar run's "
                "signals.csv and recording do; else the nominal reference set)");
  d->add_option_function<std::vector<std::string>>(
       "--json", [da](const std::vector<std::string>& v) { da->json = v.empty() ? std::string("-") : v.front(); },
       "write the JSON result to FILE, or to stdout when no FILE is given")
      ->expected(0, 1)
      ->type_name("[FILE]");
  d->add_option("--report", da->report, "write the HTML report here");
  d->add_option("--extended-params", da->extended, "write the extended model's parameter file here");
  d->add_option("--train-fraction", da->train_fraction, "share of the record used for fitting (default 0.65)");
  d->add_option("--only", da->only, "restrict the catalogue to these candidates")->delimiter(',');
  d->add_option("--threads", da->threads, "threads for the simulations of a fit (default 2)");
  d->add_flag("--quiet", da->quiet, "no progress on stderr");
  d->callback([da] { run_diagnose(*da); });

  auto ga = std::make_shared<GenerateArgs>();
  CLI::App* g = app.add_subcommand("diagnose-generate", "Write a measured-data CSV from the model with hidden "
                                                        "effects, sensor noise and quantisation (for testing diagnose)");
  g->add_option("--mode", ga->mode, "passive | active");
  g->add_option("--out", ga->out, "output CSV")->required();
  g->add_option("--truth", ga->truth, "parameter file of the 'measured' plant ([effects], [friction])");
  g->add_option("--road", ga->road, "step | iso:CLASS:KMH[:SEED]");
  g->add_option("--duration", ga->duration, "[s]");
  g->add_option("--rate", ga->rate, "sample rate [Hz]");
  g->add_option("--seed", ga->seed, "noise and multisine seed");
  g->add_option("--noise-scale", ga->noise_scale, "multiplies the default sensor noise");
  g->add_flag("--zoh", ga->zoh, "valve command held between samples (input_hold: zoh)");
  g->callback([ga] { run_generate(*ga); });
}

}  // namespace qcar::diagnose
