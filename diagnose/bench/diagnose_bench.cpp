// Wall time of a full diagnosis (issue 5, item 10): 20 s of 1 kHz data,
// passive and active, hidden body friction, on this machine.
//   diagnose_bench [--mode passive|active] [--effect NAME[,NAME]] [--duration S] [--rate HZ]
//                  [--road SPEC] [--seed N] [--json OUT] [--csv OUT]
// Prints the verdict, causes, simulations and seconds; with --json the
// figures as JSON.
#include <chrono>
#include <cstdio>
#include <fstream>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "qcar/config/load.h"
#include "qcar/diagnose/diagnose.h"
#include "qcar/diagnose/generate.h"
#include "qcar/diagnose/json.h"

int main(int argc, char** argv) {
  using namespace qcar;
  CLI::App app{"diagnose benchmark"};
  std::string mode = "passive", effects = "body_friction", json, csv, road;
  double duration = 20, rate = 1000, noise_scale = 1;
  std::uint64_t seed = 1;
  int threads = 2;
  bool quiet = false, time_sim = false;
  std::string sim_effect;
  std::vector<double> fric;
  app.add_option("--mode", mode);
  app.add_option("--effect", effects, "hidden effects, comma separated, or none");
  app.add_option("--duration", duration);
  app.add_option("--rate", rate);
  app.add_option("--road", road, "default: step (passive), iso:D:50:3 (active)");
  app.add_option("--seed", seed);
  app.add_option("--threads", threads);
  app.add_option("--noise-scale", noise_scale);
  app.add_option("--json", json);
  app.add_option("--csv", csv);
  app.add_flag("--quiet", quiet);
  std::vector<std::string> only;
  app.add_option("--only", only)->delimiter(',');
  app.add_flag("--time-sim", time_sim, "only time one replay of the data with --sim-effect");
  app.add_option("--sim-effect", sim_effect, "effect switched on in the timed replay");
  app.add_option("--friction", fric, "Fc,Fs,vs,D of the timed replay")->delimiter(',');
  CLI11_PARSE(app, argc, argv);

  diagnose::GenerateSpec g;
  g.mode = plant::mode_from_string(mode);
  g.truth = config::reference_params();
  // Long records: the step profile repeats every 10 s.
  g.truth.step_road.profile = {{1, 1, 0}, {4, -1, 0}, {7, 0, 0}, {11, 1, 0}, {14, -1, 0}, {17, 0, 0}};
  g.truth.step_road.duration = duration;
  g.duration = duration;
  g.rate = rate;
  g.seed = seed;
  g.road = road.empty() ? (g.mode == plant::Mode::Active ? "iso:D:50:3" : "step") : road;
  g.noise = diagnose::default_noise();
  for (auto& [k, v] : g.noise) v.sigma *= noise_scale;
  std::string e = effects;
  while (!e.empty()) {
    const auto c = e.find(',');
    g.truth = diagnose::with_hidden_effect(g.truth, e.substr(0, c), rate, g.ua_rms);
    e = c == std::string::npos ? "" : e.substr(c + 1);
  }
  const auto t0 = std::chrono::steady_clock::now();
  auto m = diagnose::generate(g);
  m.origin = fmt::format("bench:{}:{}", mode, effects);
  const double t_gen = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!csv.empty()) recorder::write_measured_csv(csv, m);
  if (time_sim) {
    auto p = config::reference_params();
    if (!sim_effect.empty()) p = diagnose::with_hidden_effect(p, sim_effect, rate, g.ua_rms);
    if (fric.size() == 4) {
      p.friction.model = config::FrictionModel::Stribeck;
      p.friction.coulomb_force = fric[0];
      p.friction.static_force = p.friction.breakaway_force = fric[1];
      p.friction.stribeck_speed = fric[2];
      p.friction.viscous_coefficient = fric[3];
    }
    const auto in = diagnose::make_replay_input(m, g.mode);
    for (double rtol : {1e-6, 1e-5, 1e-4}) {
      p.simulation.rtol = rtol;
      const auto t1 = std::chrono::steady_clock::now();
      plant::Rig rig(p, g.mode);
      const auto tr = diagnose::replay(p, in);
      const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
      std::printf("replay rtol %g: %.3f s for %zu rows, %ld steps, %ld rhs, %ld root events\n", rtol, dt, tr.rows,
                  tr.stats.steps, tr.stats.rhs_evals, tr.stats.root_events);
    }
    return 0;
  }
  diagnose::Options opt;
  opt.fit.threads = threads;
  opt.only = only;
  if (!quiet) opt.progress = [](const std::string& s) { std::fprintf(stderr, "%s\n", s.c_str()); };
  const auto r = diagnose::run_diagnosis(m, g.mode, config::reference_params(), opt);
  std::printf("%s\n", r.summary.c_str());
  for (const auto& c : r.causes) std::printf("  cause %s: %s\n", c.name.c_str(), c.evidence.c_str());
  std::printf("diagnose_bench: mode %s, %.0f s at %.0f Hz, effect %s: diagnosis %.2f s wall (%ld simulations), "
              "generation %.2f s\n",
              mode.c_str(), duration, rate, effects.c_str(), r.seconds, r.simulations, t_gen);
  if (!json.empty()) std::ofstream(json) << diagnose::to_json(r);
  return 0;
}
