// `qcar record report` (see record_report.h).
#include "qcar/recorder/record_report.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <map>
#include <set>

#include <fmt/format.h>

#include "qcar/recorder/cdr.h"
#include "qcar/recorder/mcap.h"
#include "qcar/report/run_page.h"

namespace qcar::recorder {

namespace mc = mcap;

namespace {

std::map<std::string, double> numbers(const cdr::Fields& f) {
  std::map<std::string, double> m;
  for (const auto& [k, v] : f)
    if (!std::holds_alternative<std::string>(v)) m[k] = cdr::as_double(v);
  return m;
}

}  // namespace

void record_report(const std::string& path, const std::string& out_arg, std::ostream& log) {
  const std::string out = !out_arg.empty() ? out_arg : std::filesystem::path(path).replace_extension(".html").string();
  const auto bytes = mc::load_file(path);
  const auto f = mc::read_all(bytes, path);
  const auto channel = [&](const std::string& topic) -> const mc::Channel* {
    for (const auto& [id, ch] : f.channels)
      if (ch.topic == topic) return &ch;
    return nullptr;
  };
  const mc::Channel* st = channel("qcar/state");
  if (!st) {
    std::vector<std::string> names;
    for (const auto& [id, ch] : f.channels) names.push_back(ch.topic);
    throw std::runtime_error(fmt::format("record report: {}: no qcar/state topic (topics: {})", path, fmt::join(names, ", ")));
  }
  struct Dec {
    std::optional<cdr::TypeSet> types;
    const cdr::StructType* type = nullptr;
  };
  const auto decoder = [&](const mc::Channel& ch) {
    const auto it = f.schemas.find(ch.schema_id);
    if (it == f.schemas.end() || it->second.encoding != "omgidl" || ch.message_encoding != "cdr")
      throw std::runtime_error(fmt::format("record report: {}: topic '{}' has no omgidl schema with cdr messages", path,
                                           ch.topic));
    Dec d;
    d.types = cdr::TypeSet::parse(std::string(it->second.data.begin(), it->second.data.end()),
                                  fmt::format("{} schema '{}'", path, it->second.name));
    d.type = &d.types->find(it->second.name);
    return d;
  };
  // Per period k: the plant's state, measurement k's source timestamp, the commands answering k.
  struct Cmd {
    double controller, rx_ns;
    std::uint64_t publish, log;
  };
  std::map<std::uint64_t, std::map<std::string, double>> state;
  std::map<std::uint64_t, std::uint64_t> meas_pub;
  std::map<std::uint64_t, std::vector<Cmd>> cmds;
  std::set<double> rigs;
  const Dec ds = decoder(*st);
  const mc::Channel* mch = channel("qcar/measurement");
  const mc::Channel* cch = channel("qcar/command");
  std::optional<Dec> dm, dc;
  if (mch) dm = decoder(*mch);
  if (cch) dc = decoder(*cch);
  for (const auto& m : f.messages) {
    if (m.channel_id == st->id) {
      auto v = numbers(cdr::decode(*ds.types, *ds.type, m.data));
      rigs.insert(v["rig"]);
      state[static_cast<std::uint64_t>(v["seq"])] = std::move(v);
    } else if (mch && m.channel_id == mch->id) {
      auto v = numbers(cdr::decode(*dm->types, *dm->type, m.data));
      meas_pub.emplace(static_cast<std::uint64_t>(v["seq"]), m.publish_time);
    } else if (cch && m.channel_id == cch->id) {
      auto v = numbers(cdr::decode(*dc->types, *dc->type, m.data));
      cmds[static_cast<std::uint64_t>(v["seq"])].push_back({v["controller"], v["rx_ns"], m.publish_time, m.log_time});
    }
  }
  if (state.empty()) throw std::runtime_error(fmt::format("record report: {}: qcar/state has no messages", path));
  if (rigs.size() > 1)
    throw std::runtime_error(fmt::format("record report: {}: qcar/state carries {} rigs; one rig per page", path, rigs.size()));

  report::RunData r;
  r.title = fmt::format("qcar record report: {}", std::filesystem::path(path).filename().string());
  r.source = fmt::format("recording {} (qcar/state per period; qcar/measurement and qcar/command for the round trips)", path);
  std::size_t rt_n = 0;
  for (const auto& [k, v] : state) {
    r.t.push_back(v.at("t"));
    r.xr.v.push_back(v.at("xr"));
    r.xb.v.push_back(v.at("xb"));
    r.xw.v.push_back(v.at("xw"));
    r.ab.v.push_back(v.at("ab"));
    r.ua.v.push_back(v.at("ua"));
    r.fhyd.v.push_back(v.at("fhyd"));
    const double ctl = v.at("controller");
    r.controller.push_back(ctl);
    r.fallback.push_back(ctl == 0 ? 1 : 0);
    // On time: the command applied over [t_k, t_k+1] answers measurement k.
    r.on_time.push_back(ctl != 0 && static_cast<std::uint64_t>(v.at("cmd_seq")) == k ? 1 : 0);
    double rt = NAN;
    const auto mp = meas_pub.find(k);
    const auto cs = cmds.find(k);
    if (mp != meas_pub.end() && mp->second > 0 && cs != cmds.end()) {
      const Cmd* use = &cs->second.front();
      for (const auto& c : cs->second)
        if (c.controller == ctl) use = &c;
      if (use->log > mp->second) {
        rt = 1e-6 * static_cast<double>(use->log - mp->second);
        ++rt_n;
      }
    }
    r.round_trip_ms.push_back(rt);
  }
  if (r.t.size() > 1) r.rate = 1.0 / ((r.t.back() - r.t.front()) / static_cast<double>(r.t.size() - 1));
  r.round_trip_how =
      "Round trip of period k from the recording: the recorder received command k (its log time) - the plant wrote "
      "measurement k (its DDS source timestamp), both CLOCK_REALTIME on this machine; the recorder is a reader beside "
      "the plant, so this is the plant's round trip plus the difference of the two readers' delivery.";
  r.facts = {{"file", path},
             {"periods (qcar/state)", std::to_string(state.size())},
             {"measurements", std::to_string(meas_pub.size())},
             {"periods with commands", std::to_string(cmds.size())},
             {"round trips", std::to_string(rt_n)},
             {"control rate [Hz] (from t)", fmt::format("{:.6g}", r.rate)},
             {"complete", f.scan.truncated ? "no: " + f.scan.truncation : "yes"}};
  for (const auto& md : f.metadata)
    for (const auto& [k, v] : md.metadata) r.facts.push_back({md.name + "." + k, v});
  r.notes.push_back("A recording carries no launch times: swaps and fallbacks are marked from qcar/state's controller "
                    "field; the scenario's kills and stops are on the page `qcar run --out DIR` writes.");
  const std::string html = report::render_run_page(r);
  const std::string tmp = out + ".tmp";
  {
    std::ofstream o(tmp, std::ios::binary | std::ios::trunc);
    if (!o) throw std::runtime_error(fmt::format("record report: cannot write '{}'", out));
    o << html;
    o.flush();
    if (!o) {
      std::remove(tmp.c_str());
      throw std::runtime_error(fmt::format("record report: cannot write '{}'", out));
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, out, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw std::runtime_error(fmt::format("record report: cannot write '{}': {}", out, ec.message()));
  }
  log << fmt::format("record report: {} -> {}: {} periods, {} round trips\n", path, out, state.size(), rt_n);
}

}  // namespace qcar::recorder
