// qcar-recorder: records qcar's DDS topics to an MCAP file.
// Records until --duration or SIGINT/SIGTERM (which close the file
// properly); a SIGKILL loses at most the open chunk. Common options and exit
// codes: the node skeleton (qcar/idl/node.h): 0 ok (--duration reached),
// 1 failure, 2 bad input, 130 stopped by a signal (the file is complete).
#include <cstdio>

#include <fmt/format.h>

#include "qcar/idl/node.h"
#include "qcar/security/secure.h"
#include "qcar/idl/topics.h"
#include "recorder_node.h"

int main(int argc, char** argv) {
  namespace qi = qcar::idl;
  qcar::recorder_app::RecorderOptions o;
  qi::NodeOptions defaults;
  defaults.name = o.name;
  qi::Node node("qcar-recorder",
                "qcar-recorder - record qcar's DDS topics to MCAP (omgidl schemas, cdr messages, zstd chunks)",
                qi::kDds | qi::kName | qi::kQuiet, defaults);
  double chunk_ms = 100;
  bool sync = false, uncompressed = false;
  std::vector<std::string> meta;
  auto& app = node.app();
  qcar::security::SecureOptions sec;  // --secure DIR --identity NAME (docs/security.md)
  qcar::security::add_secure_options(app, sec);
  app.add_option("--out", o.out, "Output FILE.mcap")->required();
  app.add_option("--topics", o.topics, "Topics to record, comma-separated (default: all: " + qi::topic_list() + ")")
      ->delimiter(',');
  app.add_option("--duration", o.duration,
                 "Record for at most S seconds (default: until the plant's run is over, or SIGINT/SIGTERM)");
  bool stay = false;
  qi::add_run_end_options(app, o.dead_after, stay);
  app.add_option("--chunk-ms", chunk_ms, "Close a chunk after this much log time [ms] (what a crash can lose)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_flag("--sync", sync, "fdatasync every chunk (survives power loss, slower)");
  app.add_flag("--uncompressed", uncompressed, "Write chunks without zstd");
  app.add_option("--batch-us", o.batch_us, "Wait this long after a wake-up before draining [us] (0: drain at once)")
      ->check(CLI::Range(0, 50000))
      ->capture_default_str();
  app.add_option("--take-max", o.take_max,
                 "Take at most N samples per topic per wake-up (0: all): bounds each wake-up's work, and paces a "
                 "recorder on a slow disk (a reliable writer then waits for it)")
      ->check(CLI::Range(0, 1 << 20))
      ->capture_default_str();
  app.add_option("--history", o.history_depth,
                 "Reader history depth per instance (against a reliable writer at least the writer's own history, "
                 "so that the replay a late-matching recorder is sent fits whole)")
      ->check(CLI::Range(16, 1 << 20))
      ->capture_default_str();
  app.add_option("--meta", meta,
                 "KEY=VALUE written into the file's \"qcar.provenance\" metadata record (repeatable; `qcar run` "
                 "gives the run's provenance this way)");
  const auto& c = node.options();
  return node.run(
      argc, argv,
      [&] {
        qcar::security::enable_security(sec, "recorder", "qcar-recorder");
        o.transport = c.transport_mode();
        o.timing = c.timing_mode();
        o.domain = c.domain;
        o.name = c.name;
        o.exit_when_plant_ends = !stay;
        o.writer.chunk_duration_ns = static_cast<std::uint64_t>(chunk_ms * 1e6);
        o.writer.sync = sync;
        if (uncompressed) o.writer.compression = "";
        for (const auto& t : o.topics) (void)qi::topic_info(t);  // unknown: bad input
        for (const auto& kv : meta) {
          const auto eq = kv.find('=');
          if (eq == std::string::npos || eq == 0)
            throw std::invalid_argument(fmt::format("--meta '{}': expected KEY=VALUE", kv));
          o.provenance[kv.substr(0, eq)] = kv.substr(eq + 1);
        }
      },
      [&] {
        qcar::recorder_app::RecorderResult r;
        {
          qcar::recorder_app::RecorderNode rn(o);
          // The readiness line `qcar run` waits for before it starts the
          // writers: every reader exists (enabled) and the file is open.
          std::fprintf(stderr, "%s domain %d, recording to %s\n", qcar::recorder_app::kReadyLine, o.domain,
                       o.out.c_str());
          std::fflush(stderr);
          r = rn.run();
        }
        for (const auto& t : r.topics) {
          // Joined late: what it could not have seen, exactly.
          std::string late;
          if (t.before_join > 0)
            late = fmt::format("; joined late: {} samples written before were no longer held", t.before_join);
          if (t.first_period && *t.first_period > 0)
            late += fmt::format("{} periods 0-{} not recorded", late.empty() ? "; " : ", ", *t.first_period - 1);
          node.note(fmt::format("{:<18} {:>10} messages, lost: {} by seq gaps, {} by DDS sample-lost; lag mean {:.3f} "
                                "ms max {:.3f} ms{}",
                                t.topic, t.messages, t.seq_gaps, t.dds_lost, t.mean_lag_s * 1e3, t.max_lag_s * 1e3,
                                late));
        }
        if (!r.plant_end.empty()) node.note(r.plant_end + ": recording ended with the run");
        node.note(fmt::format("{}: {} messages, {} bytes in {:.3f} s", r.interrupted ? "stopped" : "finished",
                              r.messages, r.bytes, r.wall_s));
        return 0;
      });
}
