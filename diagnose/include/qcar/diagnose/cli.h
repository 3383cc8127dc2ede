#pragma once
// `qcar diagnose` and `qcar diagnose-generate` (registered by sim/src/main.cpp).
//
//   qcar diagnose INPUT [--mode passive|active] [--params FILE] [--json OUT.json]
//                 [--report OUT.html] [--extended-params OUT.toml] [--train-fraction F]
//                 [--only a,b,...] [--threads N] [--quiet]
//   qcar diagnose-generate --mode passive|active --out FILE.csv [--truth PARAMS.toml]
//                 [--road step|iso:CLASS:KMH[:SEED]] [--duration S] [--rate HZ] [--seed N]
//                 [--noise-scale K] [--zoh]
// Bad input (a broken file, a mode that does not match the columns, data
// too short to split) throws qcar::cli::UsageError (exit 2); outputs are
// written only when the whole diagnosis succeeded, each atomically.

namespace CLI {
class App;
}

namespace qcar::diagnose {

void add_diagnose_command(CLI::App& app);

}  // namespace qcar::diagnose
