// qcar-replay: publishes an MCAP recording's qcar topics back onto DDS.
// Bad input (corrupt, truncated-beyond-use or non-MCAP file, unknown topic
// or type) exits 2 with a message naming the file and offset; failures 1.
#include <sys/prctl.h>

#include <csignal>
#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>

#include "qcar/security/keystore.h"
#include "qcar/security/secure.h"

#include "qcar/recorder/mcap.h"
#include "replay_node.h"

int main(int argc, char** argv) {
  namespace qi = qcar::idl;
  CLI::App app{"qcar-replay - publish a recording's qcar topics with their original timing"};
  qcar::recorder_app::ReplayOptions o;
  std::string transport = "shm", timing = "lockstep", profiles;
  app.add_option("FILE", o.file, "MCAP recording")->required();
  app.add_option("--domain", o.domain, "DDS domain id")->check(CLI::Range(0, 232));
  app.add_option("--topics", o.topics, "Topics to replay (default: all recorded qcar topics)")->delimiter(',');
  app.add_option("--rate", o.rate, "Time scale: 2 = twice as fast")->check(CLI::PositiveNumber);
  app.add_flag("--as-fast-as-possible", o.as_fast_as_possible, "Ignore the recorded timing");
  app.add_flag("--loop", o.loop, "Start again at the end (until SIGINT/SIGTERM)");
  app.add_option("--start", o.start, "Skip the first S seconds")->check(CLI::NonNegativeNumber);
  app.add_option("--wait-readers", o.wait_readers, "Wait for N readers on every topic before publishing");
  app.add_option("--timing", timing, "Writer profile set: lockstep | realtime | realtime_reliable")
      ->check(CLI::IsMember({"lockstep", "realtime", "realtime_reliable"}));
  app.add_option("--transport", transport, "shm | udp | datasharing")
      ->check(CLI::IsMember({"shm", "udp", "datasharing"}));
  app.add_option("--profiles", profiles, "QoS profiles XML (default: $QCAR_PROFILES or ../share/qcar/qcar_profiles.xml)");
  qcar::security::SecureOptions sec;
  qcar::security::add_secure_options(app, sec);
  CLI11_PARSE(app, argc, argv);

  prctl(PR_SET_PDEATHSIG, SIGTERM);
  try {
    o.transport = qi::transport_from_string(transport);
    o.timing = qi::timing_from_string(timing);
    qcar::security::enable_security(sec, "replay", "qcar-replay");
    qi::install_stop_handlers();
    qi::load_profiles(qi::find_profiles_file(profiles));
    const auto r = qcar::recorder_app::replay(o);
    std::fprintf(stderr, "qcar-replay: %s: %llu messages (%llu loops, %.3f s recorded) in %.3f s\n",
                 r.interrupted ? "stopped" : "finished", static_cast<unsigned long long>(r.messages),
                 static_cast<unsigned long long>(r.loops), r.recorded_s, r.wall_s);
    return 0;
  } catch (const qcar::recorder::mcap::McapError& e) {
    std::fprintf(stderr, "qcar-replay: error: %s\n", e.what());
    return 2;
  } catch (const qcar::security::SecurityError& e) {
    std::fprintf(stderr, "qcar-replay: error: %s\n", e.what());
    return 2;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "qcar-replay: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "qcar-replay: error: %s\n", e.what());
    return 1;
  }
}
