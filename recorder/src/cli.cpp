// `qcar record ...` subcommands (CLI11).
#include "qcar/recorder/cli.h"

#include <CLI/CLI.hpp>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include "qcar/recorder/record_report.h"
#include "qcar/recorder/tools.h"

namespace qcar::recorder {

void add_record_command(CLI::App& app) {
  auto* rec = app.add_subcommand("record", "Inspect, export and recover MCAP recordings");
  rec->require_subcommand(1);

  struct Args {
    std::string file, out, topic, ua_from = "auto";
    std::vector<std::string> topics;
    std::uint64_t limit = 0, rig = 0;
    bool json = false;
    std::string json_file;  ///< --json FILE; empty: stdout
  };
  auto a = std::make_shared<Args>();

  auto* info = rec->add_subcommand("info", "Topics, types, counts, duration, losses and status of a recording");
  info->add_option("FILE", a->file, "MCAP file")->required();
  // --json [FILE]: JSON to FILE, or to stdout when no FILE is given (as every qcar command).
  info->add_option_function<std::vector<std::string>>(
          "--json",
          [a](const std::vector<std::string>& v) {
            a->json = true;
            a->json_file = v.empty() ? std::string() : v.front();
          },
          "Write the summary as JSON to FILE, or to stdout when no FILE is given")
      ->expected(0, 1)
      ->type_name("[FILE]");
  info->callback([a] {
    if (a->json_file.empty()) return record_info(a->file, std::cout, a->json);
    std::ostringstream text;
    record_info(a->file, text, true);
    const std::string tmp = a->json_file + ".tmp";
    {
      std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
      f << text.str();
      if (!f) throw std::runtime_error("record info: --json " + a->json_file + ": cannot write " + tmp);
    }
    std::filesystem::rename(tmp, a->json_file);
  });

  auto* exp = rec->add_subcommand("export", "Export a recording to the measured-data CSV format");
  exp->add_option("FILE", a->file, "MCAP file")->required();
  exp->add_option("--out", a->out, "Output CSV (written atomically)")->required();
  exp->add_option("--topic", a->topic, "Source topic (default: the Measurement, else PlantState, topic)");
  auto* rig = exp->add_option("--rig", a->rig, "Rig key to export when several were recorded");
  exp->add_option("--ua-from", a->ua_from, "Where ua comes from: auto (the command each PlantState names as applied over [t_k, t_k+1]), state "
                                          "(PlantState.ua by seq), command (ActuatorCommand.ua by seq), none")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "state", "command", "none"}));
  exp->callback([a, rig] {
    ExportOptions o;
    o.topic = a->topic;
    if (rig->count()) o.rig = a->rig;
    o.ua_from = a->ua_from;
    record_export(a->file, a->out, o, std::cerr);
  });

  auto* cat = rec->add_subcommand("cat", "Print messages decoded from the file's own schemas (JSON lines)");
  cat->add_option("FILE", a->file, "MCAP file")->required();
  cat->add_option("--topics", a->topics, "Topics to print (default all)")->delimiter(',');
  auto* limit = cat->add_option("--limit", a->limit, "Print at most N messages");
  cat->callback([a, limit] {
    std::optional<std::uint64_t> l;
    if (limit->count()) l = a->limit;
    record_cat(a->file, std::cout, a->topics, l);
  });

  auto* recov = rec->add_subcommand("recover", "Rewrite a truncated recording with indexes, summary and footer");
  recov->add_option("FILE", a->file, "MCAP file")->required();
  recov->add_option("--out", a->out, "Output file (default: rewrite FILE in place, atomically)");
  recov->callback([a] { record_recover(a->file, a->out, std::cerr); });

  auto* rep = rec->add_subcommand("report", "HTML page of a recorded run: controllers, fallbacks, round trips (record_report.h)");
  rep->add_option("FILE", a->file, "MCAP file")->required();
  rep->add_option("--out", a->out, "Output HTML (default: FILE with .html; written atomically)");
  rep->callback([a] { record_report(a->file, a->out, std::cerr); });
}

}  // namespace qcar::recorder
