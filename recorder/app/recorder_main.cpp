// qcar-recorder: records qcar's DDS topics to an MCAP file.
// Parses arguments, loads the XML profiles, records until --duration or
// SIGINT/SIGTERM (which close the file properly), maps exceptions to exit
// codes (2 = bad input, 1 = failure). A SIGKILL loses at most the open chunk.
#include <sys/prctl.h>

#include <csignal>
#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>

#include "qcar/security/secure.h"

#include "recorder_node.h"

int main(int argc, char** argv) {
  namespace qi = qcar::idl;
  CLI::App app{"qcar-recorder - record qcar's DDS topics to MCAP (omgidl schemas, cdr messages, zstd chunks)"};
  qcar::recorder_app::RecorderOptions o;
  std::string transport = "shm", timing = "lockstep", profiles;
  double chunk_ms = 100;
  bool sync = false, uncompressed = false;
  app.add_option("--out", o.out, "Output FILE.mcap")->required();
  app.add_option("--domain", o.domain, "DDS domain id")->check(CLI::Range(0, 232));
  app.add_option("--topics", o.topics, "Topics to record (default: all qcar topics)")->delimiter(',');
  app.add_option("--duration", o.duration, "Record for S seconds (default: until SIGINT/SIGTERM)");
  app.add_option("--chunk-ms", chunk_ms, "Close a chunk after this much log time [ms] (what a crash can lose)")
      ->check(CLI::PositiveNumber);
  app.add_flag("--sync", sync, "fdatasync every chunk (survives power loss, slower)");
  app.add_flag("--uncompressed", uncompressed, "Write chunks without zstd");
  app.add_option("--timing", timing, "Reader profile set: lockstep | realtime | realtime_reliable")
      ->check(CLI::IsMember({"lockstep", "realtime", "realtime_reliable"}));
  app.add_option("--transport", transport, "shm | udp | datasharing")
      ->check(CLI::IsMember({"shm", "udp", "datasharing"}));
  app.add_option("--profiles", profiles, "QoS profiles XML (default: $QCAR_PROFILES or ../share/qcar/qcar_profiles.xml)");
  app.add_option("--name", o.name, "DDS participant name");
  app.add_option("--batch-us", o.batch_us, "Wait this long after a wake-up before draining [us] (0: drain at once)")
      ->check(CLI::Range(0, 50000));
  app.add_option("--history", o.history_depth, "Reader history depth per instance")->check(CLI::Range(16, 1 << 20));
  qcar::security::SecureOptions sec;
  qcar::security::add_secure_options(app, sec);
  CLI11_PARSE(app, argc, argv);

  prctl(PR_SET_PDEATHSIG, SIGTERM);  // never outlive a launching `qcar run`
  try {
    o.transport = qi::transport_from_string(transport);
    o.timing = qi::timing_from_string(timing);
    o.writer.chunk_duration_ns = static_cast<std::uint64_t>(chunk_ms * 1e6);
    o.writer.sync = sync;
    if (uncompressed) o.writer.compression = "";
    qcar::security::enable_security(sec, "recorder", "qcar-recorder");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "qcar-recorder: error: %s\n", e.what());
    return 2;
  }
  try {
    qi::install_stop_handlers();
    qi::load_profiles(qi::find_profiles_file(profiles));
    qcar::recorder_app::RecorderResult r;
    {
      qcar::recorder_app::RecorderNode node(o);
      // The readiness line `qcar run` waits for before it starts the writers:
      // every reader exists (enabled) and the file is open.
      std::fprintf(stderr, "%s domain %d, recording to %s\n", qcar::recorder_app::kReadyLine, o.domain,
                   o.out.c_str());
      std::fflush(stderr);
      r = node.run();
    }
    for (const auto& t : r.topics)
      std::fprintf(stderr,
                   "qcar-recorder: %-18s %10llu messages, lost: %llu by seq gaps, %llu by DDS sample-lost; "
                   "lag mean %.3f ms max %.3f ms\n",
                   t.topic.c_str(), static_cast<unsigned long long>(t.messages),
                   static_cast<unsigned long long>(t.seq_gaps), static_cast<unsigned long long>(t.dds_lost),
                   t.mean_lag_s * 1e3, t.max_lag_s * 1e3);
    std::fprintf(stderr, "qcar-recorder: %s: %llu messages, %llu bytes in %.3f s\n",
                 r.interrupted ? "stopped" : "finished", static_cast<unsigned long long>(r.messages),
                 static_cast<unsigned long long>(r.bytes), r.wall_s);
    return 0;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "qcar-recorder: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "qcar-recorder: error: %s\n", e.what());
    return 1;
  }
}
