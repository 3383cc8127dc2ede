// qcar paper: the paper's comparisons side by side with its printed values.
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>

#include "qcar/idl/node.h"
#include "qcar/cli/cli.h"
#include "qcar/app/commands.h"
#include "qcar/app/cli_util.h"
#include "qcar/cli/params.h"
#include "qcar/sim/paper.h"
#include "qcar/app/paper_report.h"

namespace qcar::app {

using namespace qcar::sim;  // the in-process runs and figures

void add_paper_command(CLI::App& app) {
  struct Options : cli::CommonOptions {  // --params
    idl::JsonOutput json;  ///< --json [FILE]
    std::string iso_class = "E";
    std::uint64_t seed = 1;
    std::string report;
  };
  auto opt = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand("paper", "Reproduce the paper's appendix, Tables III-IV and section 9");
  idl::add_json_option(*sub, opt->json, "the comparison");
  cli::add_common_options(*sub, *opt, cli::kParams);
  sub->add_option("--iso-class", opt->iso_class, "ISO 8608 class of section 9's road (default E, 'very poor')")
      ->check(CLI::IsMember({"A", "B", "C", "D", "E"}));
  sub->add_option("--seed", opt->seed, "random-road seed");
  sub->add_option("--report", opt->report, "also write an HTML page with the paper's figures from qcar's simulations (app/src/paper_report.cpp)");
  sub->callback([opt] {
    const config::Params p = cli::load_params(opt->params, "table");
    if (!opt->report.empty() && !check_report_path(opt->report).empty())
      throw UsageError("--report " + opt->report + ": " + check_report_path(opt->report));
    PaperOptions po;
    po.iso_class = opt->iso_class[0];
    po.seed = opt->seed;
    const auto report = reproduce_paper(p, po);
    if (opt->json.on) opt->json.write(report.dump(2));
    else std::cout << render_paper_text(report);
    if (!opt->report.empty()) write_file_atomic(opt->report, render_paper_report(report, p, po));
  });
}

}  // namespace qcar::app
